$schema: "https://json-schema.org/draft/2020-12/schema"
title: octotune workflow configuration
description: >
  The paper's full setting lives in config.yaml; configs/demo.yaml and configs/test.yaml overlay it.
  Grid axes are either {min, max, step} (values min + i*step, built from integer step counts) or an
  explicit list of values.
type: object
additionalProperties: false
definitions:
  int_axis:
    oneOf:
      - type: object
        additionalProperties: false
        required: [min, max]
        properties:
          min: {type: integer}
          max: {type: integer}
          step: {type: integer}
      - type: array
        minItems: 1
        items: {type: integer}
  prob_axis:
    oneOf:
      - type: object
        additionalProperties: false
        required: [min, max]
        properties:
          min: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
          max: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
          step: {type: number}
      - type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
  probability: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
required: [results, datasets, point_cloud, mapping, reduction, analysis, verification, octomap_runs]
properties:
  results:
    type: string
    description: directory of all outputs
  datasets:
    type: object
    additionalProperties: false
    required: [synthetic]
    properties:
      synthetic:
        type: object
        additionalProperties: false
        required: [enabled, environments, textures, layouts, seed, width, height, frames, keyframes]
        properties:
          enabled: {type: boolean}
          environments: {type: array, items: {enum: [building, parking]}, uniqueItems: true}
          textures: {type: array, items: {enum: [voronoi, plain]}, uniqueItems: true}
          layouts: {type: array, items: {enum: [I, O, T, L, S]}, uniqueItems: true}
          seed: {type: integer, minimum: 0}
          width: {type: integer, minimum: 32}
          height: {type: integer, minimum: 32}
          frames: {type: integer, minimum: 2}
          keyframes: {type: integer, minimum: 2}
          slam_drift: {type: number, minimum: 0}
          slam_jitter: {type: number, minimum: 0}
      recorded:
        type: object
        description: name -> directory of a recorded data set in the data-set layout
        additionalProperties: {type: string}
      join_tolerance:
        type: [number, "null"]
        description: seconds; null = half the median frame interval
  point_cloud:
    type: object
    additionalProperties: false
    required: [colour, depth_cut, voxel_size, grid]
    properties:
      colour: {type: boolean, description: "colour images into StereoSGBM (N_c = 3) instead of grey"}
      depth_cut: {type: number, exclusiveMinimum: 0}
      voxel_size: {type: number, exclusiveMinimum: 0}
      grid:
        type: object
        additionalProperties: false
        required: [min_disparity, num_disparities, block_size, disp12_max_diff, pre_filter_cap,
                   uniqueness_ratio, speckle_window_size, speckle_range, mode]
        properties:
          min_disparity: {$ref: "#/definitions/int_axis"}
          num_disparities: {$ref: "#/definitions/int_axis"}
          block_size: {$ref: "#/definitions/int_axis"}
          disp12_max_diff: {$ref: "#/definitions/int_axis"}
          pre_filter_cap: {$ref: "#/definitions/int_axis"}
          uniqueness_ratio: {$ref: "#/definitions/int_axis"}
          speckle_window_size: {$ref: "#/definitions/int_axis"}
          speckle_range: {$ref: "#/definitions/int_axis"}
          mode: {type: array, minItems: 1, items: {type: boolean}}
  mapping:
    type: object
    additionalProperties: false
    required: [resolution, max_range, grid, defaults]
    properties:
      resolution: {type: number, exclusiveMinimum: 0}
      max_range: {type: number, exclusiveMinimum: 0}
      grid:
        type: object
        additionalProperties: false
        required: [p_max, p_hit, p_miss, p_min, p_t_step, p_t_points]
        properties:
          p_max: {$ref: "#/definitions/prob_axis"}
          p_hit: {$ref: "#/definitions/prob_axis"}
          p_miss: {$ref: "#/definitions/prob_axis"}
          p_min: {$ref: "#/definitions/prob_axis"}
          p_t_step: {type: number, exclusiveMinimum: 0}
          p_t_points: {type: integer, minimum: 2}
      defaults:
        type: object
        additionalProperties: false
        required: [p_max, p_hit, p_miss, p_min, p_t]
        properties:
          p_max: {$ref: "#/definitions/probability"}
          p_hit: {$ref: "#/definitions/probability"}
          p_miss: {$ref: "#/definitions/probability"}
          p_min: {$ref: "#/definitions/probability"}
          p_t: {$ref: "#/definitions/probability"}
  reduction:
    type: object
    additionalProperties: false
    required: [seed]
    properties:
      seed: {type: integer, minimum: 0}
  analysis:
    type: object
    additionalProperties: false
    required: [train_fraction, split_seed, ranks, rank_reference, nca]
    properties:
      train_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      split_seed: {type: integer, minimum: 0}
      ranks: {type: array, minItems: 1, items: {type: integer, minimum: 1}}
      rank_reference: {type: integer, minimum: 1, description: "grid size the ranks refer to (1600 = Table 1)"}
      nca:
        type: object
        additionalProperties: false
        properties:
          solver: {enum: [sgd, lbfgs]}
          max_iter: {type: integer, minimum: 1}
          batch_size: {type: integer, minimum: 1}
          random_state: {type: integer, minimum: 0}
  verification:
    type: object
    additionalProperties: false
    required: [cloud_sets_per_dataset, settings, seed]
    properties:
      cloud_sets_per_dataset: {type: integer, minimum: 0}
      settings: {type: integer, minimum: 0}
      seed: {type: integer, minimum: 0}
  octomap_runs:
    type: object
    additionalProperties: false
    required: [cloud_sets_per_dataset]
    properties:
      cloud_sets_per_dataset: {type: integer, minimum: 0}
  report:
    type: object
    additionalProperties: false
    properties:
      dataset: {type: [string, "null"], description: "data set shown in the report's pictures (null: the first)"}
