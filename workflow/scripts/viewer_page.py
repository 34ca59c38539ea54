from probeinterp.core.logs import logged
from probeinterp.viewer.page import build_page

with logged(snakemake.log[0]):
    print(build_page(snakemake.input, snakemake.output.html))
