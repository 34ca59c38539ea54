import torch

from probeinterp.compress import quantize_checked
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    print(quantize_checked(snakemake.input.model, snakemake.input.onnx, snakemake.input.dataset,
                           snakemake.output.model, snakemake.output.check))
