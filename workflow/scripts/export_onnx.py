import torch

from probeinterp.core.logs import logged
from probeinterp.engine.export import export_checked

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    print(export_checked(snakemake.input[0], snakemake.output.model, snakemake.output.check))
