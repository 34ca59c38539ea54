$schema: "https://json-schema.org/draft/2020-12/schema"
description: probe-interp pipeline configuration
type: object
additionalProperties: false
required: [scenes]
definitions:
  objective:
    description: what every trained model optimises, and when it stops
    properties:
      loss:
        enum: [mse, mse+gradient, mse+ssim]
        default: mse
        description: "the paper's MSE, or MSE plus loss_weight x a term against blur: image-gradient L1, or 1 - SSIM (neither is an evaluation metric)"
      loss_weight: {type: number, minimum: 0, default: 0, description: weight of the loss's second term}
      validation: {type: number, minimum: 0, maximum: 0.5, default: 0, description: "share of the training grid held out to validate on; the model file keeps the best epoch's weights"}
      patience: {type: integer, minimum: 0, default: 0, description: "stop after this many epochs without a better validation loss (0: train every epoch)"}
      lr_schedule: {enum: [constant, cosine], default: constant, description: "the paper's constant learning rate, or a cosine decay from lr to zero over the epochs"}
  network:
    description: the settings CNN1 and CNN2 share
    $ref: "#/definitions/objective"
    properties:
      width: {type: integer, minimum: 4, default: 48, description: convolution channels}
      fc_out: {type: integer, minimum: 8, default: 384, description: values out of the fully connected stack}
      batch_size: {type: integer, minimum: 1, default: 32}
      epochs: {type: integer, minimum: 1, default: 100}
      lr: {type: number, exclusiveMinimum: 0, default: 0.0005}
      stages: {type: integer, minimum: 1, maximum: 5, default: 5, description: "x2 steps (the paper's 5): the base grid is the map size / 2^stages (3 at 128 x 64 gives the paper's 16 x 8)"}
  model:
    description: "CNN1 or CNN2 (the paper's networks, sections 3.1 and 3.2), or CNN2 as a correction of the IDW blend (cnn2_residual)"
    $ref: "#/definitions/network"
    unevaluatedProperties: false
  refiner:
    description: CNN3, the U-Net over the reprojected probes
    properties:  # before the $ref: defaults are filled in the order the keywords come
      width: {type: integer, minimum: 4, default: 12, description: convolution channels at full resolution (x2 per level)}
      batch_size: {type: integer, minimum: 1, default: 8}
      epochs: {type: integer, minimum: 1, default: 40}
      lr: {type: number, exclusiveMinimum: 0, default: 0.002}
      loss: {default: mse+gradient}
      loss_weight: {default: 0.5}
    $ref: "#/definitions/objective"
    unevaluatedProperties: false
properties:
  scenes:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
  scenes_dir: {type: string, default: scenes}
  grid_subsample:
    type: integer
    minimum: 1
    default: 1
    description: keep every k-th training-grid line of each scene (1 = the scene's full grid)
  grid_subsample_by_scene:
    type: object
    default: {}
    additionalProperties: {type: integer, minimum: 1}
    description: a scene's own grid_subsample, by scene name (overrides grid_subsample for that scene)
  render:
    type: object
    additionalProperties: false
    default: {}
    properties:
      height: {type: integer, minimum: 32, multipleOf: 32, default: 64}
      width: {type: integer, minimum: 64, multipleOf: 64, default: 128}
      spp: {type: integer, minimum: 1, default: 32}
      evaluation_spp:
        type: integer
        minimum: 1
        description: spp of points A-D and held-out points (default spp); each is rendered twice, and the two renders' difference is the noise floor
      max_depth: {type: integer, minimum: 1, default: 5}
      seed: {type: integer, minimum: 0, default: 0}
  capture:
    type: object
    additionalProperties: false
    default: {}
    properties:
      grid_shards: {type: integer, minimum: 1, default: 2, description: parallel capture jobs per scene grid}
  heldout:
    type: object
    additionalProperties: false
    default: {}
    properties:
      count: {type: integer, minimum: 1, default: 20, description: "held-out points a scene is scored at (the held-out tables need at least one)"}
      seed: {type: integer, minimum: 0, default: 7}
  training:
    type: object
    additionalProperties: false
    default: {}
    properties:
      encoding: {enum: [ldr, log_hdr], default: ldr}
      device: {enum: [auto, cpu, cuda], default: auto}
      seed: {type: integer, minimum: 0, default: 0}
      mixed_precision: {type: boolean, default: true, description: bf16 autocast in the forward pass, where the hardware has bf16 units (fp32 elsewhere)}
      longitude_padding:
        enum: [zeros, circular]
        default: zeros
        description: how the CNNs' convolutions pad across the longitude seam (zeros as in the paper; circular is a declared deviation)
      checkpoint_every: {type: integer, minimum: 1, default: 10, description: epochs between checkpoints}
      max_loss: {type: number, exclusiveMinimum: 0, default: 1000000, description: stop when the loss (0-255 scale) exceeds this}
      cnn1: {$ref: "#/definitions/model", default: {}}
      cnn2: {$ref: "#/definitions/model", default: {}}
      cnn2_residual: {$ref: "#/definitions/model", default: {}}
      cnn3: {$ref: "#/definitions/refiner", default: {}}
  study:
    type: object
    additionalProperties: false
    default: {}
    description: "the CNN study (config/study.yaml): settings trained beside the default models, each one factor away from the default"
    properties:
      scenes: {type: array, uniqueItems: true, default: [], items: {type: string}, description: scenes of `scenes` it trains on}
      models: {type: array, uniqueItems: true, default: [cnn1, cnn2], items: {enum: [cnn1, cnn2, cnn2_residual, cnn3]}}
      validation: {type: number, minimum: 0, maximum: 0.5, default: 0.15, description: every setting's validation split (training.<model>.validation)}
      patience: {type: integer, minimum: 0, default: 0, description: every setting's early-stopping patience in epochs}
      settings:
        type: object
        default: {}
        propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
        additionalProperties:
          type: object
          additionalProperties: false
          description: "what differs from training.<model>: a factor on its epochs or width, or any of its own keys"
          properties:
            models: {type: array, uniqueItems: true, items: {enum: [cnn1, cnn2, cnn2_residual, cnn3]}, description: "only these of the study's models (default: all of them)"}
            scenes: {type: array, uniqueItems: true, items: {type: string}, description: "only these of the study's scenes (default: all of them)"}
            epochs_factor: {type: number, exclusiveMinimum: 0}
            width_factor: {type: number, exclusiveMinimum: 0}
            lr: {type: number, exclusiveMinimum: 0}
            lr_schedule: {enum: [constant, cosine]}
            fc_out: {type: integer, minimum: 8}
            stages: {type: integer, minimum: 1, maximum: 5}
            loss: {enum: [mse, mse+gradient, mse+ssim]}
            map_height: {type: integer, minimum: 32, multipleOf: 32, description: "capture the probes and the training grid at this map height (the width twice it) and train there; scored box-filtered to render.height"}
            grid_subsample: {type: integer, minimum: 1, description: "capture the training grid at this subsampling and train on it (1: the paper's grid)"}
            loss_weight: {type: number, minimum: 0}
  probe_study:
    type: object
    additionalProperties: false
    default: {}
    description: "the probe-resolution study (config/probe_study.yaml): reproject and IDW on probes captured at multiples of the map size, scored at the held-out points and timed"
    properties:
      scenes: {type: array, uniqueItems: true, default: [], items: {type: string}, description: scenes of `scenes` it captures finer probes of}
      scales: {type: array, uniqueItems: true, default: [2], items: {type: integer, minimum: 2, maximum: 2}, description: "probe sizes as multiples of the map size, each beside the default capture's (1): the warp casts scale x scale rays a map pixel. At most 2: timed at speed.full_size_height, probes 4 x finer would be 2048 x 1024, about 100 M triangles a scene"}
  speed:
    type: object
    additionalProperties: false
    default: {}
    properties:
      repeats: {type: integer, minimum: 1, default: 1000, description: consecutive predictions timed per method (paper 1000)}
      full_size_height: {type: integer, minimum: 32, multipleOf: 32, default: 256, description: also time at this map height (paper 256)}
      full_size_repeats: {type: integer, minimum: 1, default: 100}
      max_timing_s: {type: number, exclusiveMinimum: 0, description: "stop a timing after this many seconds of predictions (at least 10 repeats): a slow method's mean needs fewer (default: no cap)"}
      full_size_depth_methods: {type: boolean, default: true, description: also time reproject and cnn3 at full_size_height (their warp costs seconds a call there in enclosed scenes on a CPU)}
      loop_frames: {type: integer, minimum: 3, default: 90, description: frames of the mirror-sphere render loop}
      frame_size: {type: integer, minimum: 16, default: 128}
      rough_sphere:
        type: object
        additionalProperties: false
        default: {}
        description: a second render loop whose sphere is rough, shaded from the GGX chain of each frame's map (prefiltered every frame, as a moving probe must be)
        properties:
          roughness: {type: number, minimum: 0, maximum: 1, default: 0.5, description: perceptual roughness of the sphere}
          frames: {type: integer, minimum: 2, default: 12, description: frames of the loop (evenly spaced along the mirror loop's path)}
      variants:
        type: array
        default: []
        description: extra CNN sizes and map sizes for the speed-accuracy trade-off
        items:
          type: object
          additionalProperties: false
          required: [scene, model, width, height]
          properties:
            scene: {type: string}
            model: {enum: [cnn1, cnn2, cnn2_residual]}
            width: {type: integer, minimum: 4}
            height: {type: integer, minimum: 32, multipleOf: 32}
  compression:
    type: object
    additionalProperties: false
    default: {}
    description: compressed inference of CNN1 and CNN2 (paper 5.3.3), each a point of the speed-accuracy trade-off
    properties:
      models:
        type: array
        uniqueItems: true
        items: {enum: [cnn1, cnn2, cnn2_residual]}
        default: [cnn1, cnn2]
      variants:
        type: array
        uniqueItems: true
        items: {enum: [int8, pruned]}
        default: [int8, pruned]
        description: which compressed variants to make and evaluate (ONNX Runtime fp32 and the torch rows always)
      pruning:
        type: object
        additionalProperties: false
        default: {}
        properties:
          ratio: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.25, description: share of every hidden convolution's channels removed}
          epochs: {type: integer, minimum: 1, default: 30, description: last epochs of training run at the pruned width (cut from the model's snapshot this many epochs before the end)}
  engine:
    type: object
    additionalProperties: false
    default: {}
    description: what engines load, beside the latlong EXRs
    properties:
      roughness:
        type: array
        minItems: 1
        default: [0.0, 0.25, 0.5, 0.75, 1.0]
        items: {type: number, minimum: 0, maximum: 1}
        description: perceptual roughness of each level of the GGX-prefiltered mip chain (alpha = roughness^2), strictly increasing
      samples: {type: integer, minimum: 2, default: 64, description: GGX importance samples per texel}
      cube_size: {type: integer, minimum: 1, description: cube face size of level 0 (default a quarter of the map width)}
      prefilter_methods:
        type: array
        uniqueItems: true
        items: {enum: [cnn1, cnn2, cnn2_residual, cnn3, reproject, idw, barycentric, nearest]}
        default: [cnn1, cnn2, cnn2_residual, cnn3, reproject, idw, barycentric, nearest]
        description: methods whose maps at points A-D are prefiltered and written as cube maps
  evaluation:
    type: object
    additionalProperties: false
    default: {}
    properties:
      bootstrap_samples: {type: integer, minimum: 100, default: 2000}
  stack_of_planes:
    type: object
    additionalProperties: false
    default: {}
    description: "volume scenes also trained as a stack of planes, one CNN1 per grid level (config/stack.yaml): results/tables/stack.csv"
    properties:
      scenes: {type: array, uniqueItems: true, items: {type: string}, default: []}
