# Paper scene 3, "forest": trees, shrubs and rocks; one dominant colour, green.
description: forest clearing with trees, shrubs and rocks under a hazy sky (paper scene 3)
exposure: 1.5
geometry:
  seed: 3
  ground: {min: [-100, -60], max: [140, 140], color: [0.2, 0.32, 0.1]}
  objects:
    - shape: cylinder             # trees around and between the paths
      placement: scatter
      count: 140
      region: [[-10, 14], [44, 62]]
      size: {x: [0.3, 0.6], y: [4, 9], z: [0.3, 0.6]}
      colors: [[0.3, 0.2, 0.1], [0.25, 0.17, 0.09]]
      clearance: 0.1
      crown:
        size: {x: [2.5, 5], y: [3, 6], z: [2.5, 5]}
        colors: [[0.12, 0.4, 0.08], [0.18, 0.5, 0.1], [0.08, 0.3, 0.06], [0.25, 0.45, 0.12]]
    - shape: sphere               # shrubs, below the object's height
      placement: scatter
      count: 120
      region: [[0, 23], [34, 52]]
      elevation: [-0.3, 0]
      size: {x: [0.5, 1.5], y: [0.5, 1.1], z: [0.5, 1.5]}
      colors: [[0.15, 0.45, 0.1], [0.22, 0.55, 0.15], [0.1, 0.35, 0.05]]
      clearance: 0
    - shape: sphere               # rocks
      placement: scatter
      count: 30
      region: [[0, 23], [34, 52]]
      elevation: [-0.2, 0]
      size: {x: [0.6, 2.0], y: [0.3, 0.9], z: [0.6, 2.0]}
      colors: [[0.45, 0.45, 0.42], [0.35, 0.35, 0.33]]
      clearance: 0
lighting:
  sky: {type: sunsky, sun_direction: [-0.3, 0.75, 0.55], turbidity: 5}
roi:
  height: 1.5
  polygons: [[[2, 25], [32, 25], [32, 50], [2, 50]]]
probes:                           # the outer 3 x 3 spans the ROI corner to corner: the probes' hull is the ROI
  grids:
    - {min: [2, 25], max: [32, 50], counts: [3, 3]}
    - {min: [5, 28], max: [29, 47], counts: [4, 6]}
grid: {origin: [2.485, 25.485], spacing: [0.97, 0.97]}
points: {A: [14.125, 37.125], B: [25.765, 44.885], C: [9.3, 31.7], D: [21.6, 41.2]}
