from probeinterp.capture.render import scene_geometry
from probeinterp.core.logs import logged
from probeinterp.evaluation.probe_study import probe_study_methods, probe_study_rows
from probeinterp.evaluation.render_loop import loop_path
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    probes = dict(zip(snakemake.params.scales, snakemake.input.probes))
    methods = probe_study_methods(probes, triangulation, snakemake.params.height)
    speed = snakemake.params.speed
    rows = probe_study_rows(scene, methods, snakemake.input.heldout, snakemake.input.repeat,
                            loop_path(scene.positions("points"), speed["loop_frames"]), speed["repeats"],
                            speed["full_size_height"], speed["full_size_repeats"],
                            scene_geometry(scene, snakemake.params.max_depth, snakemake.threads), speed["max_timing_s"])
    write_layout_table(rows, "probe_study", snakemake.output[0], per_scene=True)
