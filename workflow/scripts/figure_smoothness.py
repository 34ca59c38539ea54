import numpy as np

from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_smoothness

with logged(snakemake.log[0]):
    changes = {}
    for scene, path in zip(snakemake.params.scenes, snakemake.input):
        with np.load(path) as data:
            changes[scene] = {name: data[name] for name in data.files}
    plot_smoothness(changes, snakemake.output[0])
