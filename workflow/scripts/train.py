from probeinterp.logs import logged
from probeinterp.train import train

with logged(snakemake.log[0]):
    training = snakemake.params.training
    train(
        snakemake.wildcards.model,
        snakemake.input.dataset,
        snakemake.output.model,
        reprojected_path=snakemake.input.get("reprojected"),
        **snakemake.params.settings,
        seed=training["seed"],
        device=training["device"],
        threads=snakemake.threads,
        checkpoint_every=training["checkpoint_every"],
        max_loss=training["max_loss"],
        mixed_precision=training["mixed_precision"],
        padding=training["longitude_padding"],
        height=int(snakemake.wildcards.get("height", 0)) or None,
        scene=snakemake.wildcards.scene,
        history_path=snakemake.output.history,
        summary_path=snakemake.output.summary,
        snapshot_epoch=snakemake.params.get("snapshot_epoch"),
        snapshot_path=snakemake.output.get("snapshot"),
    )
