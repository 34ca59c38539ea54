from probeinterp.core.logs import logged
from probeinterp.evaluation.paper import write_paper_comparison

with logged(snakemake.log[0]):
    write_paper_comparison({"mse": snakemake.input.mse, "lpips": snakemake.input.lpips}, snakemake.output[0])
