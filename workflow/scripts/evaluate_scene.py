from pathlib import Path

from probeinterp.core.logs import logged
from probeinterp.evaluation.evaluate import evaluate_points, metric_table
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    folders = {m: Path(snakemake.input.truth).parent / "predictions" / m for m in snakemake.params.methods}
    folders[snakemake.params.noise_floor] = snakemake.input.repeat
    frame = evaluate_points(scene, snakemake.input.truth, folders, Triangulation.from_json(snakemake.input.triangulation))
    for metric, path in snakemake.output.items():
        write_layout_table(metric_table(frame, metric), metric, path, per_scene=True)
