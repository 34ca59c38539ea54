# Paper scene 2, "room": a hall full of irregular, unevenly spread detail, lit by indoor lamps only.
description: detailed room with furniture clustered at one end, warm indoor lights (paper scene 2)
exposure: -0.5
geometry:
  seed: 2
  enclosure:
    min: [-6, 0, 5]
    max: [8, 4.2, 24]
    floor_color: [0.45, 0.3, 0.18]
    wall_color: [0.75, 0.68, 0.55]
    ceiling_color: [0.85, 0.85, 0.8]
  objects:
    - shape: cube                 # low furniture: tables, benches, chests (under the object's height)
      placement: scatter
      count: 40
      region: [[-5.5, 5.5], [7.5, 15]]
      size: {x: [0.4, 1.6], y: [0.3, 0.9], z: [0.4, 1.4]}
      colors: [[0.55, 0.3, 0.12], [0.35, 0.2, 0.1], [0.7, 0.1, 0.1], [0.2, 0.25, 0.6], [0.8, 0.7, 0.2]]
    - shape: cube                 # a few low pieces in the sparse half
      placement: scatter
      count: 6
      region: [[-5.5, 15], [7.5, 23.5]]
      size: {x: [0.5, 1.2], y: [0.3, 0.8], z: [0.5, 1.2]}
      colors: [[0.55, 0.3, 0.12], [0.2, 0.5, 0.3]]
    - shape: cube                 # tall cabinets and shelves along the walls, outside the ROI
      placement: array
      count: 9
      start: [-5.7, 6.5]
      step: [0, 2.0]
      size: {x: [0.5, 0.5], y: [1.8, 2.6], z: [1.2, 1.8]}
      colors: [[0.3, 0.18, 0.08], [0.6, 0.55, 0.5], [0.15, 0.3, 0.5]]
      clearance: 0.4              # their fronts (x = -5.45) stay 0.45 m from the probes on the ROI edge x = -5
    - shape: cube                 # paintings on the opposite wall
      placement: array
      count: 8
      start: [7.95, 7.0]
      step: [0, 2.2]
      elevation: [1.6, 2.2]
      size: {x: [0.05, 0.05], y: [0.6, 1.2], z: [0.8, 1.5]}
      colors: [[0.9, 0.2, 0.1], [0.1, 0.4, 0.8], [0.9, 0.8, 0.1], [0.1, 0.6, 0.2]]
    - shape: sphere               # hanging lamp shades, above the object's height
      placement: scatter
      count: 10
      region: [[-4, 7], [6, 22]]
      elevation: [2.8, 3.3]
      size: {x: [0.3, 0.6], y: [0.3, 0.6], z: [0.3, 0.6]}
      colors: [[0.9, 0.9, 0.85]]
      clearance: 0
    - shape: cube                 # ceiling beams
      placement: array
      count: 6
      start: [1, 7.5]
      step: [0, 3.0]
      elevation: [3.9, 3.9]
      size: {x: [14, 14], y: [0.3, 0.3], z: [0.35, 0.35]}
      colors: [[0.3, 0.17, 0.08]]
lighting:
  point_lights:                   # lamps below the beams; fewer towards the far end
    - {position: [-2, 3.0, 9], intensity: [14, 11, 7]}
    - {position: [4, 3.0, 10], intensity: [14, 11, 7]}
    - {position: [-2, 3.0, 16], intensity: [11, 9, 6]}
    - {position: [4, 3.0, 20], intensity: [8, 6.5, 4]}
    - {position: [1, 3.0, 13], intensity: [10, 8, 5.5]}
render: {spp_scale: 4, evaluation_spp_scale: 2}  # indoor light bounces a lot: more samples for a clean ground truth
roi:
  height: 1.3
  polygons: [[[-5, 6], [7, 6], [7, 23], [-5, 23]]]
probes:                           # 3 x 7 from ROI corner to ROI corner: the probes' hull is the ROI
  grids:
    - {min: [-5, 6], max: [7, 23], counts: [3, 7]}
grid: {origin: [-4.55, 6.35], spacing: [0.9, 0.9]}
points: {A: [-0.95, 13.55], B: [2.65, 20.75], C: [2.3, 10.4], D: [4.8, 16.4]}
