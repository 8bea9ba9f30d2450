# Tiny: for the workflow tests.
datasets:
  synthetic:
    environments: [building, parking]
    textures: [voronoi]
    layouts: [T]
    width: 192
    height: 108
    frames: 10
    keyframes: 4

point_cloud:
  grid:
    block_size: {min: 5, max: 5}
    disp12_max_diff: {min: 1, max: 1}
    pre_filter_cap: {min: 30, max: 30}
    uniqueness_ratio: {min: 5, max: 15, step: 10}
    speckle_window_size: {min: 200, max: 200}
    speckle_range: {min: 1, max: 2, step: 1}
    num_disparities: {min: 16, max: 16}

mapping:
  grid:
    p_max: {min: 0.74, max: 0.98, step: 0.12}
    p_hit: {min: 0.62, max: 0.74, step: 0.12}
    p_miss: {min: 0.14, max: 0.38, step: 0.24}
    p_min: {min: 0.02, max: 0.14, step: 0.12}

analysis:
  train_fraction: 0.5

verification:
  cloud_sets_per_dataset: 1
  settings: 1

octomap_runs:
  cloud_sets_per_dataset: 1
