from pathlib import Path

from probeinterp.core.device import select_device
from probeinterp.core.logs import logged
from probeinterp.evaluation.evaluate import evaluate_heldout
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.methods.loader import load_methods
from probeinterp.methods.repeat import RepeatRender
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    methods = load_methods(snakemake.params.methods, Path(snakemake.input.models[0]).parent, snakemake.input.probes,
                           triangulation, device=str(select_device(snakemake.params.device)))
    methods[RepeatRender.name] = RepeatRender(snakemake.input.repeat)
    summary, points = evaluate_heldout(scene, methods, snakemake.input.heldout, snakemake.params.bootstrap_samples,
                                       triangulation, snakemake.output.predictions)
    write_layout_table(summary, "heldout", snakemake.output.summary, per_scene=True)
    write_layout_table(points, "heldout_points", snakemake.output.points, per_scene=True)
