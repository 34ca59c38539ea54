from probeinterp.core.logs import logged
from probeinterp.evaluation.tables import loss_table, read_summaries, training_time_table, write_layout_table

with logged(snakemake.log[0]):
    summaries = read_summaries(snakemake.input.summaries)
    write_layout_table(loss_table(summaries), "loss", snakemake.output.loss)
    write_layout_table(training_time_table(summaries), "training_time", snakemake.output.time)
