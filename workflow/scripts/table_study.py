from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_cnn_study
from probeinterp.evaluation.study import study_table
from probeinterp.evaluation.tables import write_layout_table

with logged(snakemake.log[0]):
    frame = study_table(snakemake.params.runs, snakemake.params.settings)
    write_layout_table(frame, "cnn_study", snakemake.output.table)
    plot_cnn_study(frame, snakemake.output.figure)
