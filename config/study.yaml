# The CNN study (issue 21), on top of the default config:
#   snakemake -c2 all --configfile config/config.yaml config/study.yaml
# Each setting changes one factor of the CNNs' training against the default config's, on room (where
# CNN1's LPIPS gap to IDW is largest) and building; every setting trains with the same validation split and
# keeps its best epoch. results/tables/cnn_study.csv, results/figures/cnn_study.png (README, "The CNN study").
# Not yet a factor here: the map size and the grid density, which need captures at another render size or
# grid_subsample (run the whole config at `render.height: 128` or `grid_subsample: 1` to compare those).
study:
  scenes: [room, building]
  models: [cnn1, cnn2, cnn2_residual]  # cnn2_residual: CNN2 correcting the IDW blend (a declared deviation)
  validation: 0.15
  patience: 100             # stop after 100 epochs without a better validation MSE (where more epochs stop helping)
  settings:
    default: {}
    epochs_x4: {epochs_factor: 4}
    epochs_x16: {epochs_factor: 16}
    width_x2: {width_factor: 2}
    stages_3: {stages: 3}     # the paper's 16 x 8 base grid at 128 x 64
    gradient_loss: {loss: mse+gradient, loss_weight: 0.1}
    ssim_loss: {loss: mse+ssim, loss_weight: 0.2}
