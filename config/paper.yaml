# The paper's scale (section 3.4): 512x256 maps, the paper's grids and probe counts, Adam 5e-4,
# batch 32 / 16 and 16 384 / 8 192 epochs. Meant for a GPU or a cluster, not for a laptop.
scenes: [building, room, forest, corridor, city]
scenes_dir: scenes
grid_subsample: 1
grid_subsample_by_scene: {city: 1}  # the default config's entry, undone: every scene on its full grid
render: {height: 256, width: 512, spp: 64, max_depth: 6, seed: 0}
capture: {grid_shards: 16}
heldout: {count: 200, seed: 7}
training:
  encoding: ldr
  device: auto
  seed: 0
  checkpoint_every: 256
  mixed_precision: true
  cnn1: {width: 48, fc_out: 384, batch_size: 32, epochs: 16384, lr: 0.0005, lr_schedule: constant}
  cnn2: {width: 48, fc_out: 384, batch_size: 16, epochs: 8192, lr: 0.0005, lr_schedule: constant}
  cnn2_residual: {width: 48, fc_out: 384, batch_size: 16, epochs: 8192, lr: 0.0005, lr_schedule: constant}
  cnn3: {width: 24, batch_size: 16, epochs: 2048, lr: 0.001, loss: mse+gradient, loss_weight: 0.5}
compression: {variants: [int8], pruning: {ratio: 0.25, epochs: 1024}}
evaluation: {bootstrap_samples: 10000}
speed:
  {repeats: 1000, full_size_height: 256, full_size_repeats: 1000, loop_frames: 300, frame_size: 256,
   variants: [{scene: building, model: cnn1, width: 24, height: 256}, {scene: building, model: cnn1, width: 48, height: 128}]}
