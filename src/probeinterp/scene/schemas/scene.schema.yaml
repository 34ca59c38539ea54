$schema: "https://json-schema.org/draft/2020-12/schema"
description: a probe-interp scene (scenes/<name>.yaml)
type: object
additionalProperties: false
required: [geometry, lighting, roi, probes, grid, points]
definitions:
  xz: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
  coordinates:
    description: "a position in the coordinates the scene varies in: [x, z] with roi.height, [x, y, z] with roi.height_range"
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 3
  xyz: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
  rgb: {type: array, items: {type: number, minimum: 0}, minItems: 3, maxItems: 3}
  range: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
  size:
    type: object
    additionalProperties: false
    required: [x, y, z]
    description: ranges of the full extents along x, y (height) and z
    properties: {x: {$ref: "#/definitions/range"}, y: {$ref: "#/definitions/range"}, z: {$ref: "#/definitions/range"}}
  object_group:
    type: object
    additionalProperties: false
    required: [shape, placement, count, size]
    properties:
      shape: {enum: [cube, cylinder, sphere]}
      placement: {enum: [scatter, array]}
      count: {type: integer, minimum: 1}
      region: {type: array, items: {$ref: "#/definitions/xz"}, minItems: 2, maxItems: 2}
      start: {$ref: "#/definitions/xz"}
      step: {$ref: "#/definitions/xz"}
      size: {$ref: "#/definitions/size"}
      elevation: {$ref: "#/definitions/range", default: [0, 0]}
      colors: {type: array, items: {$ref: "#/definitions/rgb"}, minItems: 1, default: [[0.5, 0.5, 0.5]]}
      emission: {$ref: "#/definitions/rgb"}
      clearance: {type: number, minimum: 0, default: 0.5, description: kept free around every capture position}
      crown:
        type: object
        additionalProperties: false
        required: [size]
        description: a sphere on top of each primitive (a tree's canopy)
        properties:
          size: {$ref: "#/definitions/size"}
          colors: {type: array, items: {$ref: "#/definitions/rgb"}, minItems: 1, default: [[0.2, 0.5, 0.2]]}
properties:
  description: {type: string}
  exposure: {type: number, default: 0}
  geometry:
    type: object
    additionalProperties: false
    properties:
      seed: {type: integer, minimum: 0, default: 0}
      mitsuba_xml: {type: string, description: path relative to the scene file}
      ground:
        type: object
        additionalProperties: false
        required: [min, max]
        properties: {min: {$ref: "#/definitions/xz"}, max: {$ref: "#/definitions/xz"}, color: {$ref: "#/definitions/rgb", default: [0.4, 0.4, 0.4]}}
      enclosure:
        type: object
        additionalProperties: false
        required: [min, max]
        properties:
          min: {$ref: "#/definitions/xyz"}
          max: {$ref: "#/definitions/xyz"}
          floor_color: {$ref: "#/definitions/rgb", default: [0.5, 0.5, 0.5]}
          wall_color: {$ref: "#/definitions/rgb", default: [0.6, 0.6, 0.6]}
          ceiling_color: {$ref: "#/definitions/rgb", default: [0.7, 0.7, 0.7]}
      objects: {type: array, items: {$ref: "#/definitions/object_group"}, default: []}
  lighting:
    type: object
    additionalProperties: false
    properties:
      sky:
        type: object
        additionalProperties: false
        required: [type]
        properties:
          type: {enum: [sunsky, constant]}
          sun_direction: {$ref: "#/definitions/xyz"}
          turbidity: {type: number, minimum: 1, maximum: 10, default: 3}
          scale: {type: number, exclusiveMinimum: 0, default: 1}
          radiance: {$ref: "#/definitions/rgb"}
      point_lights:
        type: array
        default: []
        items:
          type: object
          additionalProperties: false
          required: [position, intensity]
          properties: {position: {$ref: "#/definitions/xyz"}, intensity: {$ref: "#/definitions/rgb"}}
  roi:
    type: object
    additionalProperties: false
    description: "where the reflective object moves: the x-z polygons at one height (a plane) or times a height range (a volume)"
    required: [polygons]
    oneOf:
      - {required: [height], description: "planar: coordinates are [x, z]"}
      - {required: [height_range], description: "a volume: coordinates are [x, y, z]"}
    properties:
      height: {type: number}
      height_range: {$ref: "#/definitions/range", description: "[lowest, highest] y of a volume ROI"}
      polygons: {type: array, minItems: 1, items: {type: array, minItems: 3, items: {$ref: "#/definitions/xz"}}}
  probes:
    type: object
    additionalProperties: false
    properties:
      positions: {type: array, items: {$ref: "#/definitions/coordinates"}}
      grids:
        type: array
        items:
          type: object
          additionalProperties: false
          required: [min, max, counts]
          properties:
            min: {$ref: "#/definitions/coordinates"}
            max: {$ref: "#/definitions/coordinates"}
            counts: {type: array, items: {type: integer, minimum: 1}, minItems: 2, maxItems: 3}
  grid:
    type: object
    additionalProperties: false
    required: [origin, spacing]
    properties:
      origin: {$ref: "#/definitions/coordinates"}
      spacing: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 3}
  points:
    type: object
    additionalProperties: false
    required: [A, B, C, D]
    properties: {A: {$ref: "#/definitions/coordinates"}, B: {$ref: "#/definitions/coordinates"}, C: {$ref: "#/definitions/coordinates"}, D: {$ref: "#/definitions/coordinates"}}
  render:
    type: object
    additionalProperties: false
    properties:
      max_depth: {type: integer, minimum: 1}
      spp_scale: {type: number, exclusiveMinimum: 0, default: 1, description: multiplies the config's spp (noisy indoor scenes)}
      evaluation_spp_scale: {type: number, exclusiveMinimum: 0, description: "multiplies render.evaluation_spp for points A-D and held-out points (default: spp_scale)"}
  models:
    type: object
    additionalProperties: false
    description: per-scene network widths (model only what the scene requires)
    properties:
      cnn1: {type: object, additionalProperties: false, properties: {width: {type: integer, minimum: 4}}}
      cnn2: {type: object, additionalProperties: false, properties: {width: {type: integer, minimum: 4}}}
      cnn2_residual: {type: object, additionalProperties: false, properties: {width: {type: integer, minimum: 4}}}
      cnn3: {type: object, additionalProperties: false, properties: {width: {type: integer, minimum: 4}}}
