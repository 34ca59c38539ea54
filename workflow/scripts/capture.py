from probeinterp.capture import capture, capture_settings
from probeinterp.config import load_scene
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    render = snakemake.params.render
    capture(
        load_scene(snakemake.wildcards.scene, snakemake.config),
        out_dir=snakemake.output[0],
        height=render["height"],
        max_depth=render["max_depth"],
        threads=snakemake.threads,
        **capture_settings(snakemake.wildcards.capture_set, render, snakemake.params.grid_shards),
    )
