from probeinterp.capture import capture
from probeinterp.config import load_scene
from probeinterp.logs import logged

with logged(snakemake.log[0]):
    capture_set, _, shard = snakemake.wildcards.capture_set.partition("-")
    render = snakemake.params.render
    capture(
        load_scene(snakemake.wildcards.scene, snakemake.config),
        capture_set,
        snakemake.output[0],
        height=render["height"],
        spp=render["spp"],
        max_depth=render["max_depth"],
        seed=render["seed"],
        shard_index=int(shard) if shard else 0,
        shard_count=snakemake.params.grid_shards if shard else 1,
        threads=snakemake.threads,
    )
