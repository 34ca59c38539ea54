from pathlib import Path

from probeinterp.core.logs import logged
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation
from probeinterp.viewer.assets import SceneSources, build_scene_assets

with logged(snakemake.log[0]):
    files = snakemake.input
    sources = SceneSources(
        points_truth=Path(files.truth), predictions=Path(files.predictions[0]).parents[1],
        heldout_truth=Path(files.heldout), heldout_predictions=Path(files.heldout_predictions),
        metric_tables={Path(table).stem: Path(table) for table in files.tables},
        heldout_points=Path(files.heldout_points), loop_frames=Path(files.loop_frames))
    print(build_scene_assets(load_scene(snakemake.wildcards.scene, snakemake.params.scene),
                             Triangulation.from_json(files.triangulation), snakemake.params.methods, sources,
                             snakemake.output[0]))
