"""Tests of octotune.stereo: exact speckle factoring, reprojection, depth cut, voxel filter, keyframe scans."""


import cv2
import numpy as np
import pytest

from octotune import POINT_CLOUD_PARAMETERS, stereo
from octotune.dataset import Camera
from octotune.errors import InputError

#: The grid of the factoring check: 8 matcher settings x 6 speckle settings = 48 parameter sets.
FACTORING_GRID = {"num_disparities": [64], "block_size": [3, 7], "disp12_max_diff": [0, 1],
                  "pre_filter_cap": [10, 50], "uniqueness_ratio": [5], "speckle_window_size": [0, 200, 1000],
                  "speckle_range": [1, 2], "mode": [True]}
#: Table 1's middle values, num_disparities 64 (the motorcycle's ground truth peaks at ~60 px).
MOTORCYCLE_DEFAULT = {"num_disparities": 64, "block_size": 7, "disp12_max_diff": 1, "pre_filter_cap": 30,
                      "uniqueness_ratio": 15, "speckle_window_size": 200, "speckle_range": 2, "mode": True}


@pytest.fixture(scope="module")
def motorcycle():
    return stereo.motorcycle_pair()


def synthetic_pair(height=96, width=160, background=12, foreground=24, seed=0):
    """A seeded textured rectified pair: a fronto-parallel background and a nearer rectangle.

    Returns uint8 (H, W) left and right images and the true float disparity (H, W) of the left image.
    ``right[y, x - d] = left[y, x]``: each layer's texture shifts by its own integer disparity.
    """
    rng = np.random.default_rng(seed)

    def texture():
        noise = rng.uniform(0, 255, (height, width + 64)).astype(np.float32)
        return cv2.GaussianBlur(noise, (0, 0), 1.2)

    back, front = texture(), texture()
    rows, cols = np.mgrid[0:height, 0:width]
    top, bottom, left_edge, right_edge = height // 4, 3 * height // 4, width // 3, 2 * width // 3
    in_front = (rows >= top) & (rows < bottom) & (cols >= left_edge) & (cols < right_edge)
    left = np.where(in_front, front[rows, cols], back[rows, cols])
    # The right image sees the rectangle at x - foreground; elsewhere the background at x - background.
    right_in_front = (rows >= top) & (rows < bottom) & (cols + foreground >= left_edge) & \
        (cols + foreground < right_edge)
    right = np.where(right_in_front, front[rows, cols + foreground], back[rows, cols + background])
    gt = np.where(in_front, float(foreground), float(background))
    return (np.clip(left, 0, 255).astype(np.uint8), np.clip(right, 0, 255).astype(np.uint8), gt)


# ---------------------------------------------------------------------------------------------------------
# exact factoring


def _check_factoring(left, right, grid, colour=False):
    produced = list(stereo.sgbm_grid(left, right, grid, colour=colour))
    expected_params = stereo.grid_combinations(grid)
    assert [p for p, _ in produced] == expected_params
    for params, disparity in produced:
        assert list(params) == list(POINT_CLOUD_PARAMETERS)
        reference = stereo.sgbm(left, right, params, colour=colour)
        assert disparity.dtype == np.int16 and disparity.shape == left.shape[:2]
        assert np.array_equal(disparity, reference), params
    return produced


def test_grid_equals_direct_calls_on_motorcycle(motorcycle):
    """Full-size (741x500) real pair, every one of the 48 parameter sets, pixel for pixel."""
    left, right, _ = motorcycle
    produced = _check_factoring(left, right, FACTORING_GRID)
    assert len(produced) == 48
    # Speckle parameters are innermost: the first six sets share the first matcher setting.
    first = produced[0][0]
    assert all(p["block_size"] == first["block_size"] and p["pre_filter_cap"] == first["pre_filter_cap"]
               for p, _ in produced[:6])
    assert [(p["speckle_window_size"], p["speckle_range"]) for p, _ in produced[:6]] == \
        [(0, 1), (0, 2), (200, 1), (200, 2), (1000, 1), (1000, 2)]
    # The check is not vacuous: filtering removes speckles, more with a larger window.
    unfiltered, small, large = produced[0][1], produced[2][1], produced[4][1]
    invalid = -stereo.DISP_SCALE
    assert (unfiltered == invalid).sum() < (small == invalid).sum() < (large == invalid).sum()


def test_grid_equals_direct_calls_on_synthetic_pair():
    """Seeded synthetic pair, including min_disparity > 1 (a positive invalid value) and MODE_SGBM."""
    left, right, _ = synthetic_pair()
    grid = {"min_disparity": [0, 4], "num_disparities": [32], "block_size": [5], "disp12_max_diff": [1],
            "pre_filter_cap": [31], "uniqueness_ratio": [10], "speckle_window_size": [0, 50],
            "speckle_range": [1, 2], "mode": [True, False]}
    produced = _check_factoring(left, right, grid)
    assert len(produced) == 16
    assert any((d == 3 * stereo.DISP_SCALE).any() for p, d in produced if p["min_disparity"] == 4)


def test_grid_equals_direct_calls_on_generator_frames():
    """Frames of the project's own synthetic data sets (plain boxes, parking: sky and textureless areas)."""
    from octotune import synth

    camera = synth.zed_camera(320, 180)
    scene = synth.make_scene("parking", "plain", "L", seed=3)
    pose = synth.camera_path(8, seed=3)[2]
    left, right = synth.render_pair(scene, camera, pose, seed=3, frame=2, supersample=1)
    grid = {"min_disparity": [0], "num_disparities": [32], "block_size": [3, 7], "disp12_max_diff": [0, 1],
            "pre_filter_cap": [10, 50], "uniqueness_ratio": [5, 25], "speckle_window_size": [0, 100, 400],
            "speckle_range": [1, 2], "mode": [True]}
    produced = _check_factoring(left, right, grid)
    assert len(produced) == 96
    assert len({d.tobytes() for _, d in produced}) > 24   # the parameters do change these frames


def test_grid_equals_direct_calls_in_colour():
    left, right, _ = synthetic_pair(seed=3)
    bgr = [cv2.merge([img, np.roll(img, 1, axis=0), 255 - img]) for img in (left, right)]
    grid = {"num_disparities": [32], "block_size": [3], "speckle_window_size": [0, 100], "speckle_range": [1]}
    produced = _check_factoring(*bgr, grid, colour=True)
    grey = next(iter(stereo.sgbm_grid(*bgr, grid)))[1]
    assert not np.array_equal(produced[0][1], grey)  # N_c = 3 really matches colour


def test_synthetic_pair_is_recovered():
    """The synthetic pair's known disparity is what SGBM finds on almost every valid pixel."""
    left, right, gt = synthetic_pair()
    disparity = stereo.sgbm(left, right, {"num_disparities": 32, "block_size": 5})
    core = np.zeros_like(gt, dtype=bool)
    core[8:-8, 40:-8] = True                           # away from the left border the matcher cannot see
    gt_core = np.where(core, gt, np.nan)
    assert stereo.bad_pixel_rate(disparity, gt_core, threshold=1.0) < 0.1


def test_grid_validation():
    left, right, _ = synthetic_pair(height=32, width=64)
    cases = {"block_sise": [3], "block_size": [4], "num_disparities": [40], "uniqueness_ratio": [-1],
             "mode": ["yes"], "speckle_range": [1, 1], "pre_filter_cap": [2.5]}
    for name, values in cases.items():
        wanted = name if name != "block_sise" else "'block_sise'"
        with pytest.raises(InputError, match=wanted):
            stereo.sgbm_grid(left, right, {name: values})     # raised at the call, before iterating
    for bad in (0, -16):
        with pytest.raises(InputError, match="num_disparities.*multiple of 16"):
            stereo.sgbm(left, right, {"num_disparities": bad})
    with pytest.raises(InputError, match="right image"):
        stereo.sgbm_grid(left, right[:, :-1], {})


# ---------------------------------------------------------------------------------------------------------
# points


def test_constant_disparity_reprojects_to_fx_b_over_d():
    camera = Camera(width=40, height=30, fx=500.0, fy=500.0, cx=19.5, cy=14.5, baseline=0.12)
    d_pixels = 12.5
    disparity = np.full((30, 40), int(d_pixels * 16), dtype=np.int16)
    points = stereo.disparity_to_points(disparity, camera)
    assert points.dtype == np.float32 and points.shape == (30 * 40, 3)
    depth = 500.0 * 0.12 / d_pixels
    np.testing.assert_allclose(points[:, 2], depth, rtol=1e-6)
    # Row-major pixel order; pixel (x=0, y=0) is at ((0 - cx) Z / fx, (0 - cy) Z / fx, Z).
    np.testing.assert_allclose(points[0], [-19.5 * depth / 500.0, -14.5 * depth / 500.0, depth], rtol=1e-6)
    np.testing.assert_allclose(points[41], [(1 - 19.5) * depth / 500.0, (1 - 14.5) * depth / 500.0, depth],
                               rtol=1e-6)


def test_depth_cut_and_invalid_pixels():
    # fx B = 80 exactly in binary: 10 px (160/16) is exactly 8 m, 159/16 px is beyond it.
    camera = Camera(width=6, height=1, fx=160.0, fy=160.0, cx=2.0, cy=0.0, baseline=0.5)
    disparity = np.array([[160, 159, -16, 0, 320, 1]], dtype=np.int16)
    points = stereo.disparity_to_points(disparity, camera, depth_cut=8.0)
    np.testing.assert_array_equal(points[:, 2], np.float32([8.0, 4.0]))
    # With min_disparity 2 the invalid value is (2 - 1) * 16 = 16, a positive disparity that must vanish.
    marker = np.array([[16, 160]], dtype=np.int16)
    camera2 = Camera(width=2, height=1, fx=160.0, fy=160.0, cx=0.0, cy=0.0, baseline=0.5)
    assert stereo.disparity_to_points(marker, camera2, 100.0, min_disparity=2).shape == (1, 3)
    assert stereo.disparity_to_points(marker, camera2, 100.0, min_disparity=0).shape == (2, 3)
    with pytest.raises(InputError, match="baseline"):
        stereo.disparity_to_points(disparity, Camera(6, 1, 160.0, 160.0, 2.0, 0.0, 0.0))


def test_to_world():
    angle = np.pi / 2
    T_wc = np.eye(4)
    T_wc[:3, :3] = [[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]]
    T_wc[:3, 3] = [1.0, 2.0, 3.0]
    world = stereo.to_world(np.float32([[0, 0, 2], [1, 0, 0]]), T_wc)
    assert world.dtype == np.float32
    np.testing.assert_allclose(world, [[3, 2, 3], [1, 2, 2]], atol=1e-6)   # z-axis -> x-axis, x -> -z
    with pytest.raises(InputError, match="4x4"):
        stereo.to_world(np.zeros((1, 3)), np.eye(3))


#: Hand-made points; min bound (0.01, 0.02, 0.0), so Open3D's anchor is (-0.04, -0.03, -0.05) for 0.1 m.
HAND_POINTS = [[0.01, 0.02, 0.00],    # A  cell (0, 0, 0): (0.05, 0.05, 0.05) / 0.1 = (0.5, 0.5, 0.5)
               [0.09, 0.02, 0.00],    # B  cell (1, 0, 0): 0.13 / 0.1 = 1.3 (PCL's origin grid: A's cell)
               [0.05, 0.05, 0.04],    # C  cell (0, 0, 0): (0.9, 0.8, 0.9)
               [0.31, 0.31, 0.26],    # D  cell (3, 3, 3): (3.5, 3.4, 3.1)
               [0.34, 0.33, 0.30],    # E  cell (3, 3, 3): (3.8, 3.6, 3.5)
               [0.01, 0.70, 0.00]]    # F  cell (0, 7, 0): (0.5, 7.3, 0.5)


def test_voxel_filter_centroids_on_a_min_bound_anchored_grid():
    out = stereo.voxel_filter(np.float32(HAND_POINTS), 0.1)
    assert out.dtype == np.float32 and out.flags.c_contiguous
    # One centroid per cell, sorted by x, then y, then z: F, mean(A, C), B, mean(D, E).
    np.testing.assert_allclose(out, [[0.01, 0.70, 0.0], [0.03, 0.035, 0.02], [0.09, 0.02, 0.0],
                                     [0.325, 0.32, 0.28]], atol=1e-7)
    # The grid moves with the minimum bound: a point G at x = -0.05 puts the anchor at x = -0.10, so that
    # A, B, C share cell 1 on x ((0.11, 0.19, 0.15) / 0.1), D and E cell 4, F cell 1 and G cell 0 (y 7).
    moved = stereo.voxel_filter(np.float32(HAND_POINTS + [[-0.05, 0.70, 0.0]]), 0.1)
    np.testing.assert_allclose(moved, [[-0.05, 0.70, 0.0], [0.01, 0.70, 0.0], [0.05, 0.03, 0.04 / 3],
                                       [0.325, 0.32, 0.28]], atol=1e-7)


def test_voxel_filter_edge_cases():
    assert stereo.voxel_filter(np.zeros((0, 3)), 0.1).shape == (0, 3)
    assert stereo.voxel_filter([], 0.1).dtype == np.float32
    one = stereo.voxel_filter(np.float64([[1.5, -2.25, 3.0]]))
    assert one.tobytes() == np.float32([[1.5, -2.25, 3.0]]).tobytes()
    for bad in (0.0, -0.1, float("nan"), True):
        with pytest.raises(InputError, match="voxel_size"):
            stereo.voxel_filter(np.float32(HAND_POINTS), bad)
    with pytest.raises(InputError, match="voxel_size"):
        stereo.voxel_filter(np.zeros((0, 3)), 0.0)
    with pytest.raises(InputError, match="finite"):
        stereo.voxel_filter([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        stereo.voxel_filter(np.zeros((4, 2)))
    with pytest.raises(InputError, match="too wide"):                   # 1e9 m / 0.1 m > 2**31 cells
        stereo.voxel_filter([[0.0, 0.0, 0.0], [1e9, 0.0, 0.0]], 0.1)


def _centroids_by_dictionary(points, voxel_size):
    """Independent reference: Open3D's anchoring (min bound - voxel / 2), a dict of cells, mean per cell,
    then the centroids sorted lexicographically."""
    points = np.asarray(points, dtype=np.float64)
    anchor = points.min(axis=0) - voxel_size / 2
    groups = {}
    for point in points:
        groups.setdefault(tuple(np.floor((point - anchor) / voxel_size).astype(int)), []).append(point)
    centroids = [np.mean(groups[cell], axis=0) for cell in groups]
    return np.array(sorted(map(tuple, np.float32(centroids))), dtype=np.float32)


@pytest.mark.parametrize("centre, spread, voxel", [(0.0, 4.0, 0.5), (1000.0, 3.0, 0.1), (-7.3, 500.0, 0.25)])
def test_voxel_filter_matches_an_independent_grouping(centre, spread, voxel):
    rng = np.random.default_rng(11)
    points = (centre + rng.uniform(-spread, spread, (3000, 3))).astype(np.float32)
    points[1000:2000] = points[:1000] + np.float32(0.3 * voxel)       # many cells with several points
    expected = _centroids_by_dictionary(points, voxel)
    out = stereo.voxel_filter(points, voxel)
    assert out.shape == expected.shape and 1000 < len(out) < 3000
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-5 * max(1.0, abs(centre)))


def test_voxel_filter_is_deterministic():
    rng = np.random.default_rng(7)
    points = rng.uniform(-4, 4, (50_000, 3)).astype(np.float32)
    first, second = stereo.voxel_filter(points), stereo.voxel_filter(points.copy())
    assert first.tobytes() == second.tobytes()
    # Another input order gives the same cells (the min bound does not change), possibly other last bits.
    shuffled = stereo.voxel_filter(points[rng.permutation(len(points))])
    assert shuffled.shape == first.shape
    np.testing.assert_allclose(shuffled, first, rtol=0, atol=1e-6)
    # The output is sorted lexicographically, with one centroid per occupied cell of Open3D's grid.
    assert np.array_equal(np.lexsort(first.T[::-1]), np.arange(len(first)))
    anchor = points.astype(np.float64).min(axis=0) - 0.05
    cells = np.floor((points.astype(np.float64) - anchor) / 0.1).astype(np.int64)
    assert len(first) == len(np.unique(cells, axis=0))


# ---------------------------------------------------------------------------------------------------------
# keyframes and images


def _synthetic_camera(width=160, height=96):
    return Camera(width=width, height=height, fx=120.0, fy=120.0, cx=79.5, cy=47.5, baseline=0.1)


def test_keyframe_clouds_world_scans():
    left, right, _ = synthetic_pair()
    camera = _synthetic_camera()
    second = np.eye(4)
    angle = 0.3
    second[:3, :3] = [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    second[:3, 3] = [0.5, 0.0, 1.0]
    matcher = {"num_disparities": 32, "block_size": 5}
    # A 3000-pixel speckle window removes the whole near rectangle (48 x 53 pixels at 24 px).
    speckles = {"speckle_window_size": [0, 3000], "speckle_range": [2]}
    scans = stereo.keyframe_clouds([(left, right), (left, right)], [np.eye(4), second], camera, matcher,
                                   speckles)
    assert list(scans) == [(0, 2), (3000, 2)]
    for key, frames in scans.items():
        assert len(frames) == 2
        (origin0, points0), (origin1, points1) = frames
        np.testing.assert_array_equal(origin1, [0.5, 0.0, 1.0])
        assert origin0.dtype == np.float64 and points0.dtype == np.float32
        # The stage equals the plain chain: direct StereoSGBM call, reprojection, world frame, voxel filter.
        disparity = stereo.sgbm(left, right, {**matcher, "speckle_window_size": key[0], "speckle_range": 2})
        camera_points = stereo.disparity_to_points(disparity, camera)
        np.testing.assert_array_equal(points0, stereo.voxel_filter(camera_points))
        np.testing.assert_array_equal(points1, stereo.voxel_filter(stereo.to_world(camera_points, second)))
    # Background 12 px -> 1.0 m, rectangle 24 px -> 0.5 m; the large window removes the 0.5 m plane.
    near, far = scans[(0, 2)][0][1][:, 2], scans[(3000, 2)][0][1][:, 2]
    assert 0.4 < near.min() < 0.6 and 0.95 < near.max() < 1.1
    assert far.min() > 0.8 and len(far) < len(near)


def test_keyframe_clouds_keeps_an_empty_scan_with_a_warning():
    left, right, _ = synthetic_pair()
    with pytest.warns(stereo.EmptyCloudWarning, match="frame-A"):
        scans = stereo.keyframe_clouds([(left, right)], [np.eye(4)], _synthetic_camera(),
                                       {"num_disparities": 32}, [(0, 1)], depth_cut=0.1,
                                       frame_names=["frame-A"])
    (origin, points), = scans[(0, 1)]
    assert points.shape == (0, 3) and points.dtype == np.float32
    np.testing.assert_array_equal(origin, [0.0, 0.0, 0.0])


def test_keyframe_clouds_errors():
    left, right, _ = synthetic_pair()
    pairs = [(left, right)]
    no_baseline = Camera(160, 96, 120.0, 120.0, 79.5, 47.5, 0.0)
    with pytest.raises(InputError, match="baseline"):
        stereo.keyframe_clouds(pairs, [np.eye(4)], no_baseline, {"num_disparities": 32}, [(0, 1)])
    with pytest.raises(InputError, match="camera is 320x96"):
        stereo.keyframe_clouds(pairs, [np.eye(4)], _synthetic_camera(width=320), {}, [(0, 1)])
    with pytest.raises(InputError, match="poses"):
        stereo.keyframe_clouds(pairs, [np.eye(4)] * 2, _synthetic_camera(), {"num_disparities": 32}, [(0, 1)])
    with pytest.raises(InputError, match="speckle_range"):
        stereo.keyframe_clouds(pairs, [np.eye(4)], _synthetic_camera(), {}, {"speckle_range": [-1]})
    with pytest.raises(InputError, match="unknown StereoSGBM parameter 'speckle_range'"):
        stereo.keyframe_clouds(pairs, [np.eye(4)], _synthetic_camera(), {"speckle_range": 1}, [(0, 1)])


def test_load_pair_errors(tmp_path):
    left, right, _ = synthetic_pair()
    left_path, right_path = tmp_path / "left.png", tmp_path / "right.png"
    cv2.imwrite(str(left_path), left)
    cv2.imwrite(str(right_path), right)
    loaded_left, loaded_right = stereo.load_pair(left_path, right_path)
    assert np.array_equal(loaded_left, left) and np.array_equal(loaded_right, right)
    with pytest.raises(InputError, match="missing.png"):
        stereo.load_pair(left_path, tmp_path / "missing.png")
    garbage = tmp_path / "garbage.png"
    garbage.write_bytes(b"not a png at all")
    with pytest.raises(InputError, match="garbage.png.*not a readable image"):
        stereo.load_pair(garbage, right_path)
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), right[:, :-2])
    with pytest.raises(InputError, match="small.png.*differs"):
        stereo.load_pair(left_path, small)
    # Paths work in keyframe_clouds too, and the scan equals the one from the arrays.
    camera = _synthetic_camera()
    from_paths = stereo.keyframe_clouds([(left_path, right_path)], [np.eye(4)], camera,
                                        {"num_disparities": 32}, [(0, 1)])
    from_arrays = stereo.keyframe_clouds([(left, right)], [np.eye(4)], camera, {"num_disparities": 32}, [(0, 1)])
    assert np.array_equal(from_paths[(0, 1)][0][1], from_arrays[(0, 1)][0][1])


# ---------------------------------------------------------------------------------------------------------
# real-pair validation


def test_bad_pixel_rate_counts():
    disparity = np.int16([[16 * 10, 16 * 10, -16, 16 * 5]])
    gt = np.array([[11.5, 13.0, 4.0, np.inf]])
    # pixel 0: |10 - 11.5| <= 2 good; pixel 1: 3 px off, bad; pixel 2: invalid, bad; pixel 3: no ground truth.
    assert stereo.bad_pixel_rate(disparity, gt, 2.0) == pytest.approx(2 / 3)
    assert stereo.bad_pixel_rate(disparity, gt, 3.5) == pytest.approx(1 / 3)
    assert np.isnan(stereo.bad_pixel_rate(disparity, np.full((1, 4), np.nan)))


def test_motorcycle_bad_pixel_rate(motorcycle):
    """Default and best-of-grid bad-2.0 on the real pair; the grid does not contain the default."""
    left, right, gt = motorcycle
    assert np.nanmax(np.where(np.isfinite(gt), gt, np.nan)) < MOTORCYCLE_DEFAULT["num_disparities"]
    default = stereo.bad_pixel_rate(stereo.sgbm(left, right, MOTORCYCLE_DEFAULT), gt)
    grid = {**{k: [v] for k, v in MOTORCYCLE_DEFAULT.items()}, "block_size": [3, 5], "uniqueness_ratio": [5, 10]}
    rates = [stereo.bad_pixel_rate(d, gt) for _, d in stereo.sgbm_grid(left, right, grid)]
    # The 64 px left strip the matcher cannot see is ~9 % of the pixels; SGBM gets most of the rest right.
    assert 0.09 < min(rates) <= default < 0.25
