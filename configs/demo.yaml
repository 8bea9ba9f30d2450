# The paper's structure at a size that runs end to end in minutes on 2 cores:
# one data set per environment and texture, demo-size frames, a reduced Table 1 grid, the full Table 2.
datasets:
  synthetic:
    layouts: [T]
    width: 640
    height: 360
    frames: 36
    keyframes: 12

point_cloud:
  grid:
    block_size: {min: 3, max: 7, step: 4}
    disp12_max_diff: {min: 0, max: 1, step: 1}
    pre_filter_cap: {min: 30, max: 30}
    uniqueness_ratio: {min: 5, max: 15, step: 10}
    speckle_window_size: {min: 200, max: 600, step: 400}
    speckle_range: {min: 1, max: 2, step: 1}
    num_disparities: {min: 48, max: 48}

verification:
  cloud_sets_per_dataset: 1
  settings: 2

octomap_runs:
  cloud_sets_per_dataset: 1
