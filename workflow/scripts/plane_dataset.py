import logging

from probeinterp.core.logs import logged
from probeinterp.learning.planes import split_planes

with logged(snakemake.log[0]):
    counts = split_planes(snakemake.input.dataset, [snakemake.params.height], [snakemake.output[0]])
    logging.getLogger("plane_dataset").info("%s %s: %d samples at height %g", snakemake.wildcards.scene,
                                            snakemake.wildcards.plane, counts[0], snakemake.params.height)
