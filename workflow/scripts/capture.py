from probeinterp.capture.render import capture
from probeinterp.core.logs import logged
from probeinterp.scene.config import load_scene

with logged(snakemake.log[0]):
    # params.capture["positions"] (grid_subsample, heldout) are what load_scene draws this set's positions from
    capture(load_scene(snakemake.wildcards.scene, snakemake.config), out_dir=snakemake.output[0],
            threads=snakemake.threads, **snakemake.params.capture["render"])
