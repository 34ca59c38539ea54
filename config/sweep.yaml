# The optional speed-accuracy sweep, on top of the default config (README, "Configs"):
#   .venv/bin/snakemake -c2 all --configfile config/config.yaml config/sweep.yaml
# CNN variants of other widths and map sizes, trained like the main models and scored on the held-out
# points, in the trade-off table and figure (their time: results/benchmarks/).
speed:
  variants:
    - {scene: building, model: cnn1, width: 16, height: 64}
    - {scene: building, model: cnn1, width: 48, height: 64}
    - {scene: building, model: cnn1, width: 32, height: 32}
