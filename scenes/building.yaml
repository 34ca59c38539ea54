# Paper scene 1, "simple building": a stone floor and a colonnade of eleven columns under an open sky.
# 800 m across; probes dense in the centre, where the object spends its time.
description: floor, eleven columns and a sunny sky (paper scene 1)
exposure: 1.5
geometry:
  seed: 1
  ground: {min: [-1500, -1500], max: [1500, 1500], color: [0.55, 0.5, 0.42]}
  objects:
    - shape: cylinder            # the colonnade, between training-grid cells
      placement: array
      count: 11
      start: [-336, 16]
      step: [64, 0]
      size: {x: [12, 12], y: [90, 90], z: [12, 12]}
      colors: [[0.85, 0.82, 0.75]]
    - shape: cube                # the architrave the columns carry
      placement: array
      count: 1
      start: [-16, 16]
      step: [0, 0]
      elevation: [90, 90]
      size: {x: [660, 660], y: [10, 10], z: [18, 18]}
      colors: [[0.75, 0.7, 0.62]]
lighting:
  sky: {type: sunsky, sun_direction: [0.45, 0.6, -0.66], turbidity: 3}
render: {evaluation_spp_scale: 2}  # keeps the evaluation noise floor under 10 % of the best method's MSE
roi:
  height: 6
  polygons: [[[-400, -400], [400, -400], [400, 400], [-400, 400]]]
probes:
  grids:
    - {min: [-80, -80], max: [80, 80], counts: [3, 3]}
  positions: [[-200, -200], [0, -200], [200, -200], [-200, 0], [200, 0], [-200, 200], [0, 200], [200, 200],
              [-400, -400], [0, -400], [400, -400], [-400, 0], [400, 0], [-400, 400], [0, 400], [400, 400]]
grid: {origin: [-384, -384], spacing: [32, 32]}
points: {A: [-128, 128], B: [256, -256], C: [40, -150], D: [-250, 300]}
