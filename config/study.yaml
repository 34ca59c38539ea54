# The CNN study (issue 21), on top of the default config:
#   snakemake -c2 all --configfile config/config.yaml config/study.yaml
# Each setting changes one factor of the CNNs' training against the default config's, on room (where
# CNN1's LPIPS gap to IDW is largest) and building; every setting trains with the same validation split and
# keeps its best epoch. results/tables/cnn_study.csv, results/figures/cnn_study.png (README, "The CNN study").
# map_x2, map_x4 and grid_full train on captures of their own (results/<scene>/study/captures/): the probes and
# the grid at 256 x 128 or 512 x 256, and the paper's whole grid (4 x the default's samples); every model is
# scored at 128 x 64. A setting's `models:` and `scenes:` limit it to those of the study's.
study:
  scenes: [room, building]
  models: [cnn1, cnn2, cnn2_residual]  # cnn2_residual: CNN2 correcting the IDW blend (a declared deviation)
  validation: 0.15
  patience: 100             # stop after 100 epochs without a better validation MSE (where more epochs stop helping)
  settings:
    default: {}
    epochs_x4: {epochs_factor: 4}
    epochs_x16: {epochs_factor: 16}
    epochs_half: {epochs_factor: 0.5}       # the schedule half as long: what the default did not cut (docs/methods.md)
    epochs_quarter: {epochs_factor: 0.25}
    constant_rate: {lr_schedule: constant, epochs_factor: 1.5}  # the paper's constant rate, 300 / 150 epochs (the default before its cosine)
    width_x2: {width_factor: 2}
    stages_3: {stages: 3}     # the paper's 16 x 8 base grid at 128 x 64
    gradient_loss: {loss: mse+gradient, loss_weight: 0.1}
    ssim_loss: {loss: mse+ssim, loss_weight: 0.2}
    map_x2: {map_height: 128}     # 256 x 128 maps: a base grid of 8 x 4 (the paper's 512 x 256 gives 16 x 8)
    grid_full: {grid_subsample: 1}  # the paper's grid density
    # two factors at once, where one alone left CNN1 improving at its last epoch: the paper's grid, 4 x the epochs
    grid_full_epochs_x4: {grid_subsample: 1, epochs_factor: 4, scenes: [room]}
    map_x4: {map_height: 256, models: [cnn1], scenes: [building]}  # the paper's 512 x 256 and 16 x 8 grid (about 35 min on one core)
