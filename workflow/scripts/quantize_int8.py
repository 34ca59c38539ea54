import torch

from probeinterp.core.logs import logged
from probeinterp.engine.quantize import quantize_checked

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    print(quantize_checked(snakemake.input.model, snakemake.input.onnx, snakemake.input.dataset,
                           snakemake.output.model, snakemake.output.check))
