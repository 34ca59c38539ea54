from probeinterp.compress import pruned_initial
from probeinterp.logs import logged
from probeinterp.train import train

with logged(snakemake.log[0]):
    training, pruning = snakemake.params.training, snakemake.params.pruning
    width, initial = pruned_initial(snakemake.input.snapshot, pruning["ratio"])
    train(
        snakemake.wildcards.model,
        snakemake.input.dataset,
        snakemake.output.model,
        **dict(snakemake.params.settings, width=width, epochs=pruning["epochs"]),
        initial=initial,
        seed=training["seed"],
        device=training["device"],
        threads=snakemake.threads,
        checkpoint_every=training["checkpoint_every"],
        max_loss=training["max_loss"],
        mixed_precision=training["mixed_precision"],
        padding=training["longitude_padding"],
        scene=snakemake.wildcards.scene,
        history_path=snakemake.output.history,
        summary_path=snakemake.output.summary,
    )
