import pandas as pd

from probeinterp.core.logs import logged
from probeinterp.evaluation.tables import write_layout_table

with logged(snakemake.log[0]):
    frame = pd.concat([pd.read_csv(path) for path in snakemake.input], ignore_index=True)
    write_layout_table(frame, snakemake.wildcards.table, snakemake.output[0])
