import torch

from probeinterp.core.logs import logged
from probeinterp.learning.dataset import pack_reprojected
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    summary = pack_reprojected(snakemake.input.dataset, snakemake.input.probes,
                               Triangulation.from_json(snakemake.input.triangulation), snakemake.output[0])
    print(f"packed {summary}")
