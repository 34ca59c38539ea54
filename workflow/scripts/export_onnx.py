import torch

from probeinterp.export import export_checked
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    print(export_checked(snakemake.input[0], snakemake.output.model, snakemake.output.check))
