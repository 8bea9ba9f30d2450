# octotune: the paper's full setting (Sensors 2021, 21(21), 7004).
# configs/demo.yaml and configs/test.yaml overlay this file: `snakemake --configfile configs/demo.yaml`.
# Grid axes are {min, max, step} (values min + i*step from integer step counts) or an explicit list.

results: results

datasets:
  # The paper's 20 recordings are not public: the default is the synthetic generator that mimics them,
  # 2 environments x 2 box textures x 5 tetromino layouts = 20 data sets.
  synthetic:
    enabled: true
    environments: [building, parking]
    textures: [voronoi, plain]
    layouts: [I, O, T, L, S]
    seed: 2021
    width: 1280          # ZED HD720, the authors' calibration
    height: 720
    frames: 120          # images per data set (two orbits)
    keyframes: 40        # ORB-SLAM2-style keyframes among them
    slam_drift: 0.003     # position error per metre of path (and heading error per radian of orbit)
    slam_jitter: 0.005    # m of independent per-keyframe position noise
  # Recorded data sets in the data-set layout of the README: name -> directory.
  recorded: {}
  join_tolerance: null   # seconds; null = half the median frame interval

point_cloud:             # Table 1
  colour: false          # grey images into StereoSGBM (N_c = 1); P1 = 8 N_c B_s^2, P2 = 32 N_c B_s^2
  depth_cut: 8.0         # m along the principal axis
  voxel_size: 0.1        # m, voxel filter before mapping
  grid:
    min_disparity: {min: 0, max: 0}
    num_disparities: {min: 80, max: 80}
    block_size: {min: 3, max: 15, step: 4}
    disp12_max_diff: {min: 0, max: 1, step: 1}
    pre_filter_cap: {min: 10, max: 50, step: 10}
    uniqueness_ratio: {min: 5, max: 35, step: 10}
    speckle_window_size: {min: 200, max: 1000, step: 200}
    speckle_range: {min: 1, max: 2, step: 1}
    mode: [true]         # StereoSGBM::MODE_HH

mapping:                 # Table 2
  resolution: 0.1        # m, OctoMap leaf size
  max_range: 4.0         # m, beams truncated beyond
  grid:
    p_max: {min: 0.5, max: 0.98, step: 0.12}
    p_hit: {min: 0.5, max: 0.98, step: 0.12}
    p_miss: {min: 0.02, max: 0.38, step: 0.12}
    p_min: {min: 0.02, max: 0.38, step: 0.12}
    p_t_step: 0.12       # reduction: p_t from p_min to p_max in steps of 0.12
    p_t_points: 9        # optimisation: 9 thresholds from p_min to p_max
  defaults: {p_max: 0.971, p_hit: 0.7, p_miss: 0.4, p_min: 0.1192, p_t: 0.5}

reduction:
  seed: 7004             # permutation of the N_p N_o pairs split into N_d groups (eq. 13)

analysis:
  train_fraction: 0.7
  split_seed: 2021
  ranks: [1, 400, 800, 1200, 1600]   # naive-map ranks of the cloud sets optimised
  rank_reference: 1600               # ranks refer to a grid of this size; smaller grids take the same quantiles
  nca: {solver: sgd, random_state: 0}

verification:           # every run checks the replay engine against graph2tree on a sample
  cloud_sets_per_dataset: 1
  settings: 3
  seed: 1

octomap_runs:           # graph2tree maps with OctoMap's defaults kept (.ot and .bt) for octovis
  cloud_sets_per_dataset: 2

report:
  dataset: null
