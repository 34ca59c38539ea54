from probeinterp.capture.render import capture
from probeinterp.core.logs import logged
from probeinterp.scene.config import load_scene

with logged(snakemake.log[0]):
    # params.capture["scene"]: the config this set's positions are drawn from (grid_subsample, heldout), no more
    capture(load_scene(snakemake.wildcards.scene, snakemake.params.capture["scene"]), out_dir=snakemake.output[0],
            threads=snakemake.threads, **snakemake.params.capture["render"])
