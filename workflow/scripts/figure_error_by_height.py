import pandas as pd

from probeinterp.figures import plot_error_by_height
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    frames = {scene: pd.read_csv(path) for scene, path in zip(snakemake.params.scenes, snakemake.input.points)}
    plot_error_by_height(frames, snakemake.params.methods, snakemake.output[0])
