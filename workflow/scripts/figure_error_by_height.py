import pandas as pd

from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_error_by_height

with logged(snakemake.log[0]):
    frames = {scene: pd.read_csv(path) for scene, path in zip(snakemake.params.scenes, snakemake.input.points)}
    plot_error_by_height(frames, snakemake.params.methods, snakemake.output[0])
