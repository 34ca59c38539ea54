# Adds the int8 and the pruned CNN1 / CNN2 variants (compression.variants) and their evaluation,
# results/tables/compression.csv, to another config:
#   snakemake -c2 all --configfile config/config.yaml config/pruning.yaml
# Adds ten trainings of the last 30 epochs at the pruned width (their time: results/benchmarks/prune/).
compression: {variants: [int8, pruned]}
