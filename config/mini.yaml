# CI smoke: the whole DAG in a few minutes on two cores; tiny maps, sparse grids, few steps.
scenes: [building, corridor, courtyard]
scenes_dir: scenes
grid_subsample: 4
render: {height: 32, width: 64, spp: 4, max_depth: 3, seed: 0}
capture: {grid_shards: 2}
heldout: {count: 4, seed: 7}
training:
  encoding: ldr
  device: cpu
  seed: 0
  checkpoint_every: 2
  mixed_precision: true
  cnn1: {width: 8, fc_out: 64, batch_size: 8, epochs: 3, lr: 0.0005}
  cnn2: {width: 8, fc_out: 64, batch_size: 8, epochs: 2, lr: 0.0005}
  cnn2_residual: {width: 8, fc_out: 64, batch_size: 8, epochs: 2, lr: 0.0005}
  cnn3: {width: 4, batch_size: 8, epochs: 2, lr: 0.002, loss: mse+gradient, loss_weight: 0.5}
compression: {variants: [int8, pruned], pruning: {epochs: 1}}  # CI covers both compressed variants
engine: {roughness: [0.0, 0.5, 1.0], samples: 16}
evaluation: {bootstrap_samples: 200}
speed:
  {repeats: 20, full_size_height: 64, full_size_repeats: 5, loop_frames: 12, frame_size: 32,
   variants: [{scene: corridor, model: cnn1, width: 4, height: 32}]}
stack_of_planes: {scenes: [courtyard]}  # CI covers the stack-of-planes comparison
study:  # CI covers a three-setting CNN study (config/study.yaml), one on a capture of its own
  scenes: [building]
  models: [cnn2_residual]
  validation: 0.2
  patience: 1
  settings: {default: {}, ssim_loss: {loss: mse+ssim, loss_weight: 0.2}, map_x2: {map_height: 64}}
probe_study: {scenes: [building], scales: [2]}  # CI covers the probe-resolution study, on the CNN study's map_x2 probes
