from pathlib import Path

from probeinterp.config import load_scene
from probeinterp.evaluate import predict_points
from probeinterp.logs import logged
from probeinterp.methods import load_methods
from probeinterp.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.config)
    name = snakemake.wildcards.method
    models_dir = Path(snakemake.input.model).parent if "model" in snakemake.input.keys() else None
    triangulation = Triangulation.from_json(snakemake.input.triangulation) if models_dir is None else None
    method = load_methods([name], models_dir, snakemake.input.get("probes"), triangulation)[name]
    predict_points(method, scene, Path(snakemake.output[0]).parent)
