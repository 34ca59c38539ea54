# Paper scene 5, "city": buildings along two main streets; the ROI is the L-shaped pair of streets.
description: city blocks along an L-shaped pair of streets, afternoon sun (paper scene 5)
exposure: 1.5
geometry:
  seed: 5
  ground: {min: [-200, -300], max: [260, 150], color: [0.3, 0.3, 0.32]}
  objects:
    - shape: cube                 # buildings; placements over a street (a grid point) are rejected
      placement: scatter
      count: 260
      region: [[-70, -165], [125, 40]]
      size: {x: [8, 22], y: [8, 70], z: [8, 22]}
      colors: [[0.7, 0.62, 0.5], [0.55, 0.55, 0.6], [0.8, 0.78, 0.72], [0.45, 0.3, 0.25], [0.6, 0.65, 0.7], [0.85, 0.7, 0.45]]
      clearance: 1.0
    - shape: cube                 # kerbs and street furniture, low
      placement: scatter
      count: 60
      region: [[-45, -140], [100, 8]]
      size: {x: [0.5, 2.5], y: [0.5, 1.2], z: [0.5, 2.5]}
      colors: [[0.2, 0.35, 0.2], [0.6, 0.1, 0.1], [0.2, 0.2, 0.22]]
      clearance: 0
lighting:
  sky: {type: sunsky, sun_direction: [0.6, 0.5, 0.62], turbidity: 3}
render: {evaluation_spp_scale: 4}  # keeps the evaluation noise floor under 10 % of the best method's MSE (evaluation warns above)
roi:
  height: 1.8
  polygons:
    - [[-45, 8], [100, 8], [100, -11], [-45, -11]]
    - [[23, -11], [40, -11], [40, -140], [23, -140]]
probes:
  # On the L's outline, so the probes' hull holds the whole ROI: 8 along the street's north edge (z = 8),
  # 7 along its south edge (z = -11, the side street's corners among them) and 5 pairs down both edges of
  # the side street (x = 23 and 40) to its far end.
  positions: [[-45, 8], [-24.3, 8], [-3.6, 8], [17.1, 8], [37.9, 8], [58.6, 8], [79.3, 8], [100, 8],
              [-45, -11], [-22, -11], [0, -11], [23, -11], [40, -11], [70, -11], [100, -11],
              [23, -36.8], [40, -36.8], [23, -62.6], [40, -62.6], [23, -88.4], [40, -88.4],
              [23, -114.2], [40, -114.2], [23, -140], [40, -140]]
grid: {origin: [-44.5, 7.5], spacing: [2, 2]}
points: {A: [-4.5, -0.5], B: [35.5, -56.5], C: [62.3, 2.1], D: [27.4, -101.7]}
