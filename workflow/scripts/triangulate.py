from probeinterp.config import load_scene
from probeinterp.logs import logged
from probeinterp.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.config)
    Triangulation.build(scene.probes).to_json(snakemake.output[0])
