from pathlib import Path

from probeinterp.core.logs import logged
from probeinterp.core.panorama import read_exr, to_ldr
from probeinterp.evaluation.figures import plot_predictions

with logged(snakemake.log[0]):
    panels = {}
    for scene, truth_dir, exposure in zip(snakemake.params.scenes, snakemake.input.truth, snakemake.params.exposures):
        panels[scene] = {}
        for point in snakemake.params.points:
            images = {"ground truth": to_ldr(read_exr(Path(truth_dir) / f"{point}.exr")[0], exposure)}
            for method in snakemake.params.methods:
                path = Path(truth_dir).parent / "predictions" / method / f"{point}.exr"
                images[method.upper() if method.startswith("cnn") else method] = to_ldr(read_exr(path)[0], exposure)
            panels[scene][point] = images
    plot_predictions(panels, snakemake.output.predictions, snakemake.output.errors)
