from pathlib import Path

from probeinterp.core.device import select_device
from probeinterp.core.logs import logged
from probeinterp.evaluation.evaluate import evaluate_heldout
from probeinterp.evaluation.tables import write_table
from probeinterp.methods.loader import load_methods
from probeinterp.methods.repeat import RepeatRender
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.config)
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    methods = load_methods(snakemake.params.methods, Path(snakemake.input.models[0]).parent, snakemake.input.probes,
                           triangulation, device=str(select_device(snakemake.config["training"]["device"])))
    methods[RepeatRender.name] = RepeatRender(snakemake.input.repeat)
    summary, points = evaluate_heldout(scene, methods, snakemake.input.heldout, snakemake.params.bootstrap_samples,
                                       triangulation)
    write_table(summary, snakemake.output.summary, index=["metric", "method"], columns="scene", values="mean")
    write_table(points, snakemake.output.points, index=["point", "y"], columns="method", values="mse")
