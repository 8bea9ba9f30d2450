"""octotune: which parameters of a stereo point cloud and OctoMap pipeline matter, and what to set them to.

A reproduction of Sensors 2021, 21(21), 7004 as a Snakemake workflow.  All logic lives in this package;
the workflow's ``scripts/`` only call it.
"""

__version__ = "0.1.0"

#: Point cloud (OpenCV StereoSGBM) parameter names, in Table 1 order.
POINT_CLOUD_PARAMETERS = (
    "min_disparity",
    "num_disparities",
    "block_size",
    "disp12_max_diff",
    "pre_filter_cap",
    "uniqueness_ratio",
    "speckle_window_size",
    "speckle_range",
    "mode",
)
#: Parameters of one matcher call; the speckle parameters are applied after it.
MATCHER_PARAMETERS = POINT_CLOUD_PARAMETERS[:6] + ("mode",)
SPECKLE_PARAMETERS = ("speckle_window_size", "speckle_range")
#: OctoMap parameter names, in Table 2 order.
OCTOMAP_PARAMETERS = ("p_max", "p_hit", "p_miss", "p_min", "p_t")
#: OctoMap's defaults (the baseline of the paper).
OCTOMAP_DEFAULTS = {"p_max": 0.971, "p_hit": 0.7, "p_miss": 0.4, "p_min": 0.1192, "p_t": 0.5}
