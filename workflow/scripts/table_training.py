from probeinterp.core.logs import logged
from probeinterp.evaluation.tables import loss_table, read_summaries, training_time_table, write_table

with logged(snakemake.log[0]):
    summaries = read_summaries(snakemake.input.summaries)
    write_table(loss_table(summaries), snakemake.output.loss, index="scene", columns="model", values="last_loss")
    write_table(training_time_table(summaries), snakemake.output.time, index="scene", columns="model", values="wall_s")
