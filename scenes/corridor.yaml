# Paper scene 4, "spaceship corridor": a narrow grey corridor with light strips; 25 uniform probes.
description: narrow grey sci-fi corridor, ribs and ceiling light strips (paper scene 4)
exposure: 0.5
geometry:
  seed: 4
  enclosure:
    min: [5.2, 0, -29.4]
    max: [12.2, 3.0, -1.4]
    floor_color: [0.3, 0.31, 0.33]
    wall_color: [0.5, 0.52, 0.55]
    ceiling_color: [0.4, 0.41, 0.43]
  objects:
    - shape: cube                 # light strips along the ceiling
      placement: array
      count: 9
      start: [8.7, -3.0]
      step: [0, -3.1]
      elevation: [2.95, 2.95]
      size: {x: [0.5, 0.5], y: [0.04, 0.04], z: [2.0, 2.0]}
      emission: [6, 7, 8]
    - shape: cube                 # accent strips low on the walls
      placement: array
      count: 9
      start: [5.25, -3.0]
      step: [0, -3.1]
      elevation: [0.25, 0.25]
      size: {x: [0.06, 0.06], y: [0.06, 0.06], z: [2.4, 2.4]}
      emission: [1.5, 0.6, 0.2]
    - shape: cube                 # structural ribs on the left wall
      placement: array
      count: 10
      start: [5.35, -1.6]
      step: [0, -3.1]
      size: {x: [0.3, 0.3], y: [3.0, 3.0], z: [0.4, 0.4]}
      colors: [[0.35, 0.36, 0.38]]
      clearance: 0.1              # the ROI edge (and its corner probes) is 0.2 m from the ribs' faces
    - shape: cube                 # ... and on the right wall
      placement: array
      count: 10
      start: [12.05, -1.6]
      step: [0, -3.1]
      size: {x: [0.3, 0.3], y: [3.0, 3.0], z: [0.4, 0.4]}
      colors: [[0.35, 0.36, 0.38]]
      clearance: 0.1
    - shape: cube                 # wall consoles and crates
      placement: scatter
      count: 12
      region: [[11.8, -28.8], [12.1, -2]]
      size: {x: [0.2, 0.4], y: [0.5, 1.4], z: [0.6, 1.2]}
      colors: [[0.2, 0.22, 0.25], [0.6, 0.6, 0.62], [0.7, 0.45, 0.1]]
      clearance: 0.05             # at least 5 cm from the probes on the ROI edge x = 11.7
lighting:
  point_lights:                   # fill lights under the strips, so the light reaching the walls is sampled well
    - {position: [8.7, 2.5, -4.5], intensity: [2.5, 2.8, 3.1]}
    - {position: [8.7, 2.5, -10.7], intensity: [2.5, 2.8, 3.1]}
    - {position: [8.7, 2.5, -16.9], intensity: [2.5, 2.8, 3.1]}
    - {position: [8.7, 2.5, -23.1], intensity: [2.5, 2.8, 3.1]}
render: {spp_scale: 4, evaluation_spp_scale: 4}  # light strips: the noisiest ground truth
roi:
  height: 1.2
  polygons: [[[5.7, -1.9], [11.7, -1.9], [11.7, -28.9], [5.7, -28.9]]]
probes:                           # 5 x 5 uniform, from ROI corner to ROI corner: the probes' hull is the ROI
  grids:
    - {min: [5.7, -1.9], max: [11.7, -28.9], counts: [5, 5]}
grid: {origin: [6.13, -2.38], spacing: [0.857, 0.964]}
points: {A: [9.558, -6.236], B: [6.13, -17.804], C: [8.0, -11.0], D: [10.6, -24.1]}
