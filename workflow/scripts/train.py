from probeinterp.core.logs import logged
from probeinterp.learning.training import config_options, train

with logged(snakemake.log[0]):
    train(
        snakemake.wildcards.model,
        snakemake.input.dataset,
        snakemake.output.model,
        reprojected_path=snakemake.input.get("reprojected"),
        **snakemake.params.settings,
        **config_options(snakemake.params.training),
        threads=snakemake.threads,
        height=int(snakemake.wildcards.get("height", 0)) or None,
        scene=snakemake.wildcards.scene,
        history_path=snakemake.output.history,
        summary_path=snakemake.output.summary,
        snapshot_epoch=snakemake.params.get("snapshot_epoch"),
        snapshot_path=snakemake.output.get("snapshot"),
    )
