# Adds the int8 CNN1 / CNN2 (ONNX Runtime, QDQ) and their evaluation, results/tables/compression.csv, to another
# config (docs/engine.md; config/pruning.yaml adds the pruned variants too):
#   snakemake -c2 all --configfile config/config.yaml config/compression.yaml
# On 2 cores it adds about 5 minutes to the default run: twelve quantisations and one timing job a scene.
compression: {variants: [int8]}
