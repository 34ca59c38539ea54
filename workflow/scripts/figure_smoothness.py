import numpy as np

from probeinterp.figures import plot_smoothness
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    changes = {}
    for scene, path in zip(snakemake.params.scenes, snakemake.input):
        with np.load(path) as data:
            changes[scene] = {name: data[name] for name in data.files}
    plot_smoothness(changes, snakemake.output[0])
