import pandas as pd

from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_loss_curves

with logged(snakemake.log[0]):
    histories = {tuple(key): pd.read_csv(path) for key, path in zip(snakemake.params.runs, snakemake.input.histories)}
    plot_loss_curves(histories, snakemake.output[0])
