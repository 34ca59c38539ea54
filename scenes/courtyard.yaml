# A volume scene (beyond the paper's planar ROIs, its section 5.3.1): a courtyard between buildings of several
# heights, crossed by a footbridge at 4.4 m. The reflective object (a drone) flies from 1 m to 10 m, below the
# bridge and above it, so what it reflects changes with height as much as with position.
description: courtyard between buildings of several heights, with a footbridge (a volume ROI)
exposure: 1.0
geometry:
  seed: 6
  ground: {min: [-400, -400], max: [400, 400], color: [0.5, 0.47, 0.42]}
  objects:
    - shape: cube                # the north and south rows of buildings
      placement: array
      count: 3
      start: [-16, -22]
      step: [16, 0]
      size: {x: [14, 14], y: [8, 22], z: [12, 12]}
      colors: [[0.78, 0.55, 0.42], [0.6, 0.63, 0.72], [0.86, 0.82, 0.7]]
    - shape: cube
      placement: array
      count: 3
      start: [-16, 22]
      step: [16, 0]
      size: {x: [14, 14], y: [8, 22], z: [12, 12]}
      colors: [[0.7, 0.72, 0.66], [0.82, 0.6, 0.5], [0.55, 0.55, 0.6]]
    - shape: cube                # a tall west wing and a low east wing, which lets the low sun in
      placement: array
      count: 1
      start: [-22, 0]
      step: [0, 0]
      size: {x: [12, 12], y: [16, 16], z: [30, 30]}
      colors: [[0.8, 0.78, 0.74]]
    - shape: cube
      placement: array
      count: 1
      start: [22, 0]
      step: [0, 0]
      size: {x: [12, 12], y: [5, 5], z: [30, 30]}
      colors: [[0.62, 0.4, 0.32]]
    - shape: cube                # the footbridge between the wings, across the whole volume
      placement: array
      count: 1
      start: [0, 0]
      step: [0, 0]
      elevation: [4.4, 4.4]
      size: {x: [32, 32], y: [0.6, 0.6], z: [3, 3]}
      colors: [[0.3, 0.32, 0.36]]
    - shape: cube                # balconies on the west wing at two heights
      placement: array
      count: 2
      start: [-13.2, -5]
      step: [0, 10]
      elevation: [2.8, 7.2]
      size: {x: [5, 5], y: [0.4, 0.4], z: [3, 3]}
      colors: [[0.9, 0.9, 0.88]]
    - shape: cube                # a red kiosk on the ground, between the grid's columns, lower than 2.5 m
      placement: array
      count: 1
      start: [1.25, 1.25]
      step: [0, 0]
      size: {x: [1.2, 1.2], y: [2.2, 2.2], z: [1.2, 1.2]}
      colors: [[0.85, 0.12, 0.1]]
    - shape: cylinder            # trees in the strips between the volume and the buildings
      placement: scatter
      count: 3
      region: [[-9, 12.5], [9, 14.5]]
      size: {x: [0.4, 0.5], y: [2.5, 3.5], z: [0.4, 0.5]}
      colors: [[0.35, 0.25, 0.15]]
      crown: {size: {x: [2.2, 2.8], y: [2.2, 2.8], z: [2.2, 2.8]}, colors: [[0.22, 0.5, 0.2], [0.3, 0.55, 0.18]]}
    - shape: cylinder
      placement: scatter
      count: 3
      region: [[-9, -14.5], [9, -12.5]]
      size: {x: [0.4, 0.5], y: [2.5, 3.5], z: [0.4, 0.5]}
      colors: [[0.35, 0.25, 0.15]]
      crown: {size: {x: [2.2, 2.8], y: [2.2, 2.8], z: [2.2, 2.8]}, colors: [[0.22, 0.5, 0.2], [0.3, 0.55, 0.18]]}
lighting:
  sky: {type: sunsky, sun_direction: [0.55, 0.5, -0.67], turbidity: 3}
render: {evaluation_spp_scale: 2}
roi:
  height_range: [1, 10]
  polygons: [[[-10, -10], [10, -10], [10, 10], [-10, 10]]]
probes:                          # the box's corners, edge midpoints and centre at 1 m and 10 m, and 4 at 6.5 m
  grids:
    - {min: [-10, 1, -10], max: [10, 10, 10], counts: [3, 2, 3]}
    - {min: [-5, 6.5, -5], max: [5, 6.5, 5], counts: [2, 1, 2]}
grid: {origin: [-10, 1, -10], spacing: [2.5, 1.5, 2.5]}
points: {A: [0, 7, 0], B: [-10, 7, 10], C: [2.5, 5.8, -3.5], D: [-6.0, 8.6, 3.0]}
