from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_triangulations
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    scenes = [load_scene(name, snakemake.params.scene) for name in snakemake.params.scenes]
    triangulations = [Triangulation.from_json(path) for path in snakemake.input.triangulations]
    plot_triangulations(scenes, triangulations, snakemake.output[0])
