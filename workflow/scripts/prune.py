from probeinterp.core.logs import logged
from probeinterp.learning.pruning import pruned_initial
from probeinterp.learning.training import config_options, train

with logged(snakemake.log[0]):
    pruning = snakemake.params.pruning
    width, initial = pruned_initial(snakemake.input.snapshot, pruning["ratio"])
    train(
        snakemake.wildcards.model,
        snakemake.input.dataset,
        snakemake.output.model,
        **dict(snakemake.params.settings, width=width, epochs=pruning["epochs"]),
        initial=initial,
        **config_options(snakemake.params.training),
        threads=snakemake.threads,
        scene=snakemake.wildcards.scene,
        history_path=snakemake.output.history,
        summary_path=snakemake.output.summary,
    )
