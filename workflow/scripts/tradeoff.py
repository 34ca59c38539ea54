import pandas as pd

from probeinterp.core.logs import logged
from probeinterp.evaluation.figures import plot_tradeoff
from probeinterp.evaluation.tables import compressed_variants, probe_study_variants, tradeoff_table, write_layout_table

with logged(snakemake.log[0]):
    variants = [pd.read_csv(path) for path in snakemake.input.variants]
    if snakemake.input.compression:  # a config without compressed variants has no compression table
        variants.append(compressed_variants(pd.read_csv(snakemake.input.compression[0])))
    if snakemake.input.probe_study:  # nor one without the probe study a probe study table
        variants.append(probe_study_variants(pd.read_csv(snakemake.input.probe_study[0])))
    frame = tradeoff_table(pd.read_csv(snakemake.input.timing), pd.read_csv(snakemake.input.heldout), variants)
    write_layout_table(frame, "tradeoff", snakemake.output.table)
    plot_tradeoff(frame, snakemake.output.figure)
