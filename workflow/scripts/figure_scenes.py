from pathlib import Path

from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_scenes

with logged(snakemake.log[0]):
    names = snakemake.params.scenes
    panoramas = [Path(points) / "A.exr" for points in snakemake.input.points]
    plot_scenes(names, panoramas, snakemake.params.exposures, snakemake.output[0])
