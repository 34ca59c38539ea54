# Default: two paper scenes (building outdoors, room indoors) and the volume scene (courtyard), sized for a 2-core
# CPU without bf16 units; config/all_scenes.yaml adds forest, corridor and city with every other setting the same
# (README, "Default config and its trade-offs").
scenes: [building, room, courtyard]
scenes_dir: scenes
grid_subsample: 2          # every 2nd grid line: about a quarter of each paper grid
grid_subsample_by_scene: {city: 4}  # where city runs (config/all_scenes.yaml): the paper's largest grid (1210 positions), 89 samples, not 345 (README)
render: {height: 64, width: 128, spp: 64, evaluation_spp: 128, max_depth: 5, seed: 0}  # x each scene's spp scales
capture: {grid_shards: 2}
heldout: {count: 20, seed: 7}
training:
  encoding: ldr
  device: auto
  seed: 0
  checkpoint_every: 10
  mixed_precision: true
  # cosine-decayed rates for 2/3 of the epochs the constant rate had (300 / 150): held-out MSE x IDW room CNN1
  # 0.51 against 0.57, building 0.82 against 0.88; CNN2 0.82 against 0.72 and 0.95 against 0.92 (docs/methods.md)
  cnn1: {width: 32, fc_out: 384, batch_size: 16, epochs: 200, lr: 0.0005, lr_schedule: cosine}
  cnn2: {width: 24, fc_out: 384, batch_size: 16, epochs: 100, lr: 0.0005, lr_schedule: cosine}
  # CNN2 correcting IDW: as cnn2, but at a fifth of its rate and keeping the best epoch on a 15 % validation split
  # (held-out MSE x IDW 0.50-0.96 in every scene, against 0.54-1.14 as cnn2 trains: docs/methods.md); it stops 30
  # epochs after its best: in an fp32 default run the best epochs were 6-98 of 100, never more than 24 epochs
  # between two better ones, so the same models train in 36-100 epochs
  cnn2_residual: {width: 24, fc_out: 384, batch_size: 16, epochs: 100, lr: 0.0001, lr_schedule: cosine, validation: 0.15, patience: 30}
  cnn3: {width: 12, batch_size: 8, epochs: 40, lr: 0.002, loss: mse+gradient, loss_weight: 0.5}
compression: {models: [cnn1, cnn2], variants: [], pruning: {ratio: 0.25, epochs: 30}}  # int8: config/compression.yaml, + pruned: config/pruning.yaml
engine: {roughness: [0.0, 0.25, 0.5, 0.75, 1.0], samples: 64}  # GGX chain of A-D maps and the rough sphere
evaluation: {bootstrap_samples: 2000}
speed:
  repeats: 100
  full_size_height: 256
  full_size_repeats: 30     # the IDW blend takes ~4 ms at 512 x 256: 10 repeats left its mean, the ratios' base, noisy
  full_size_depth_methods: true  # reproject and cnn3 timed at full_size_height too
  loop_frames: 48
  frame_size: 128
  max_timing_s: 2.0       # a slow method's timing stops after 2 s of predictions (at least 10 repeats)
  rough_sphere: {roughness: 0.5, frames: 8}
  variants: []             # the trade-off sweep of other CNN sizes: config/sweep.yaml
