from probeinterp.core.logs import logged
from probeinterp.engine.meshes import export_checked
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    files = snakemake.input
    print(export_checked(files.probes, Triangulation.from_json(files.triangulation), snakemake.output.meshes,
                         files.heldout, snakemake.output.check))
