from pathlib import Path

from probeinterp.figures import plot_scenes
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    names = snakemake.config["scenes"]
    panoramas = [Path(points) / "A.exr" for points in snakemake.input.points]
    plot_scenes(names, panoramas, snakemake.params.exposures, snakemake.output[0])
