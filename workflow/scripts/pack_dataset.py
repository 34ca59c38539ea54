from probeinterp.core.logs import logged
from probeinterp.learning.dataset import pack
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    summary = pack(
        load_scene(snakemake.wildcards.scene, snakemake.params.scene),
        Triangulation.from_json(snakemake.input.triangulation),
        snakemake.input.grid,
        snakemake.input.probes,
        snakemake.output[0],
        snakemake.params.encoding,
    )
    print(f"packed {summary}")
