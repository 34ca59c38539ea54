# Adds the pruned CNN1 / CNN2 variants (compression.variants) to another config's int8 ones:
#   snakemake -c2 all --configfile config/config.yaml config/pruning.yaml
# About 4 min more on 2 cores with the default config: ten trainings of the last 30 epochs at the pruned width.
compression: {variants: [int8, pruned]}
