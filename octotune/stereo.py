"""The point cloud stage: StereoSGBM over a parameter grid, reprojection, depth cut, world frame, voxel filter.

Exact speckle factoring
    OpenCV's ``StereoSGBMImpl::compute`` (modules/calib3d/src/stereosgbm.cpp) runs the matcher, then a
    3x3 ``medianBlur``, and only then, when ``speckleWindowSize > 0``::

        filterSpeckles(disp, (minDisparity - 1) * DISP_SCALE, speckleWindowSize,
                       DISP_SCALE * speckleRange, buffer)

    with ``DISP_SCALE = 16``.  The speckle parameters touch nothing else, so :func:`sgbm_grid` runs the
    matcher once per matcher setting with ``speckleWindowSize = 0`` and applies ``cv2.filterSpeckles`` with
    exactly these arguments to a copy per (speckle_window_size, speckle_range): the disparities are
    identical, pixel for pixel, to one direct :func:`sgbm` call per parameter set (the tests check it).

OpenCV details worth knowing when reading results
    StereoSGBM uses ``max(preFilterCap, 15) | 1`` as the cap, so ``pre_filter_cap`` 10 and 15 (or 20 and 21)
    give identical disparities.  Invalid pixels are ``(min_disparity - 1) * 16``; valid ones are at least
    ``min_disparity * 16``.

Points
    :func:`disparity_to_points` reprojects with the camera's ``Q`` matrix in float64 (the math of
    ``cv2.reprojectImageTo3D``, restricted to valid pixels and in double precision), cuts at ``depth_cut``
    along the principal axis, and returns float32.  ``Q`` uses ``fx`` for both axes, as rectified pairs do.

Voxel filter
    :func:`voxel_filter` is Open3D's ``PointCloud.voxel_down_sample`` (the design's choice: "Open3D's
    voxel_down_sample: the centroid per voxel, as PCL's VoxelGrid"), called on the float64 points.  Open3D
    0.20 (cpp/open3d/geometry/PointCloud.cpp, checked empirically) anchors its grid at the cloud's minimum
    bound minus half a voxel, ``anchor = min(p) - voxel_size / 2`` per axis, and puts a point in cell
    ``floor((p - anchor) / voxel_size)``; PCL's ``VoxelGrid`` anchors at the origin instead.  So the cells
    move with the cloud: two points 0.01 and 0.09 m on x share a 0.1 m cell of PCL's grid but fall in two
    of Open3D's (anchor -0.04), and the cells are generally not OctoMap's voxels.  Open3D sums each cell
    in input order and returns the cells in hash-map order; :func:`voxel_filter` sorts the centroids so
    that the same input gives the same bytes.

Keyframes
    :func:`keyframe_clouds` runs one matcher setting over a data set's keyframes.  Speckle filtering only
    paints pixels invalid, so every speckle variant's points are a subset of the unfiltered map's: each
    frame is reprojected and moved to the world once, and each variant then costs one ``filterSpeckles``,
    a selection and one :func:`voxel_filter` (the same bytes as the plain chain
    ``voxel_filter(to_world(disparity_to_points(sgbm(...)), T_wc))``, which the tests check).  The voxel
    filter runs per variant because Open3D's grid depends on the variant's own minimum bound.
"""

from __future__ import annotations

import itertools
import math
import numbers
import warnings
from pathlib import Path

import cv2
import numba
import numpy as np
import open3d as o3d

from . import MATCHER_PARAMETERS, POINT_CLOUD_PARAMETERS, SPECKLE_PARAMETERS
from .errors import InputError

__all__ = ["DEFAULT_PARAMETERS", "DISP_SCALE", "EmptyCloudWarning", "bad_pixel_rate", "check_params",
           "disparity_to_points", "grid_combinations", "keyframe_clouds", "load_pair", "motorcycle_pair",
           "sgbm", "sgbm_grid", "to_world", "voxel_filter"]

#: StereoSGBM's fixed-point disparity scale (``StereoMatcher::DISP_SCALE``): int16 disparity = 16 * pixels.
DISP_SCALE = 16

#: Table 1's middle values (paper, section 4); the value of every parameter a grid leaves out.
DEFAULT_PARAMETERS = {"min_disparity": 0, "num_disparities": 80, "block_size": 7, "disp12_max_diff": 1,
                      "pre_filter_cap": 30, "uniqueness_ratio": 15, "speckle_window_size": 200,
                      "speckle_range": 2, "mode": True}


class EmptyCloudWarning(UserWarning):
    """A keyframe gave no point after the depth cut; its scan is kept, empty."""


# ---------------------------------------------------------------------------------------------------------
# parameters


def _check_value(name, value):
    """One parameter value, normalised to ``int`` (``bool`` for ``mode``); InputError names the parameter."""
    if name == "mode":
        if isinstance(value, (bool, np.bool_)) or (isinstance(value, numbers.Integral) and value in (0, 1)):
            return bool(value)
        raise InputError(f"StereoSGBM parameter 'mode' must be true or false, got {value!r}")
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"StereoSGBM parameter '{name}' must be an integer, got {value!r}")
    if isinstance(value, numbers.Real) and float(value).is_integer():
        value = int(value)
    else:
        raise InputError(f"StereoSGBM parameter '{name}' must be an integer, got {value!r}")
    if name == "num_disparities" and not (value > 0 and value % 16 == 0):
        raise InputError(f"StereoSGBM parameter 'num_disparities' must be a positive multiple of 16, got {value}")
    if name == "block_size" and not (value >= 1 and value % 2 == 1):
        raise InputError(f"StereoSGBM parameter 'block_size' must be odd and at least 1, got {value}")
    if name == "pre_filter_cap" and value < 1:
        raise InputError(f"StereoSGBM parameter 'pre_filter_cap' must be positive, got {value}")
    if name in ("uniqueness_ratio", "speckle_window_size", "speckle_range") and value < 0:
        raise InputError(f"StereoSGBM parameter '{name}' must not be negative, got {value}")
    return value


def check_params(params, names=POINT_CLOUD_PARAMETERS):
    """Validate one parameter set: dict of ``names`` (missing ones from :data:`DEFAULT_PARAMETERS`).

    Returns a new dict in ``names`` order with normalised values; raises InputError naming the parameter.
    """
    unknown = [k for k in params if k not in names]
    if unknown:
        raise InputError(f"unknown StereoSGBM parameter {unknown[0]!r}; expected one of {', '.join(names)}")
    return {n: _check_value(n, params.get(n, DEFAULT_PARAMETERS[n])) for n in names}


def _check_grid(grid, names=POINT_CLOUD_PARAMETERS):
    """Validate a grid: dict name -> list of values (a scalar is a one-value list); missing -> default."""
    unknown = [k for k in grid if k not in names]
    if unknown:
        raise InputError(f"unknown StereoSGBM parameter {unknown[0]!r} in the grid; "
                         f"expected one of {', '.join(names)}")
    out = {}
    for name in names:
        values = grid.get(name, [DEFAULT_PARAMETERS[name]])
        if isinstance(values, (str, bytes, dict)) or not np.iterable(values):
            values = [values]
        values = [_check_value(name, v) for v in values]
        if not values:
            raise InputError(f"StereoSGBM parameter '{name}': the grid gives no value")
        if len(set(values)) != len(values):
            raise InputError(f"StereoSGBM parameter '{name}': values repeat in the grid: {values}")
        out[name] = values
    return out


def _combinations(grid, names):
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def grid_combinations(grid):
    """Every parameter set of ``grid``, in :func:`sgbm_grid`'s order (matcher settings outer, speckle inner).

    Returns a list of dicts of all nine names, in POINT_CLOUD_PARAMETERS key order.
    """
    grid = _check_grid(grid)
    return [_ordered({**m, **s}) for m in _combinations(grid, MATCHER_PARAMETERS)
            for s in _combinations(grid, SPECKLE_PARAMETERS)]


def _ordered(params):
    return {n: params[n] for n in POINT_CLOUD_PARAMETERS}


# ---------------------------------------------------------------------------------------------------------
# disparity


def _matcher_image(image, colour, what):
    """uint8 (H, W) grey (BGR -> grey) or (H, W, 3) BGR, as StereoSGBM takes it."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise InputError(f"{what}: expected an 8-bit image, got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if colour:
        if image.ndim != 3 or image.shape[2] != 3:
            raise InputError(f"{what}: colour matching needs a 3-channel BGR image, got shape {image.shape}")
        return np.ascontiguousarray(image)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim != 2:
        raise InputError(f"{what}: expected a grey or BGR image, got shape {image.shape}")
    return np.ascontiguousarray(image)


def _matcher_pair(left, right, colour, what="stereo pair"):
    left = _matcher_image(left, colour, f"{what} (left image)")
    right = _matcher_image(right, colour, f"{what} (right image)")
    if left.shape != right.shape:
        raise InputError(f"{what}: left image is {left.shape[1]}x{left.shape[0]} but right image is "
                         f"{right.shape[1]}x{right.shape[0]}")
    return left, right


def _create_matcher(params, n_channels, with_speckles):
    block = params["block_size"]
    return cv2.StereoSGBM_create(
        minDisparity=params["min_disparity"], numDisparities=params["num_disparities"], blockSize=block,
        P1=8 * n_channels * block * block, P2=32 * n_channels * block * block,
        disp12MaxDiff=params["disp12_max_diff"], preFilterCap=params["pre_filter_cap"],
        uniquenessRatio=params["uniqueness_ratio"],
        speckleWindowSize=params.get("speckle_window_size", 0) if with_speckles else 0,
        speckleRange=params.get("speckle_range", 0) if with_speckles else 0,
        mode=cv2.StereoSGBM_MODE_HH if params["mode"] else cv2.StereoSGBM_MODE_SGBM)


def sgbm(left, right, params, *, colour=False):
    """One direct StereoSGBM call with every parameter set (the reference for :func:`sgbm_grid`).

    Parameters
    ----------
    left, right : uint8 (H, W) grey or (H, W, 3) BGR rectified images.
    params : dict of the nine POINT_CLOUD_PARAMETERS (missing ones from DEFAULT_PARAMETERS).
    colour : match BGR images (N_c = 3) instead of grey ones (N_c = 1, BGR converted to grey).

    Returns
    -------
    int16 (H, W) disparity in 1/16 pixel; invalid pixels are ``(min_disparity - 1) * 16``.
    """
    params = check_params(params)
    left, right = _matcher_pair(left, right, colour)
    return _create_matcher(params, 3 if colour else 1, with_speckles=True).compute(left, right)


def _filter_speckles(raw, params):
    """StereoSGBM's own speckle step (see the module docstring), on a copy of ``raw``."""
    out = raw.copy()
    if params["speckle_window_size"] > 0:
        out, _ = cv2.filterSpeckles(out, (params["min_disparity"] - 1) * DISP_SCALE,
                                    params["speckle_window_size"], DISP_SCALE * params["speckle_range"])
    return out


def sgbm_grid(left, right, grid, *, colour=False):
    """StereoSGBM for every parameter set of ``grid``, one matcher call per matcher setting.

    Parameters
    ----------
    left, right : uint8 (H, W) grey or (H, W, 3) BGR rectified images.
    grid : dict from POINT_CLOUD_PARAMETERS names to lists of values (a scalar counts as one value; a
        missing name takes its DEFAULT_PARAMETERS value).
    colour : as in :func:`sgbm`.

    Returns
    -------
    An iterator of (params, disparity) for every combination, in the product order of MATCHER_PARAMETERS with the
    SPECKLE_PARAMETERS innermost (the order of :func:`grid_combinations` and ``params.cloud_sets``):
    ``params`` a dict of all nine names, ``disparity`` a fresh int16 (H, W) array equal to what
    :func:`sgbm` returns for ``params``.  The grid and images are validated at the call;
    matching runs lazily as the iterator advances.
    """
    grid = _check_grid(grid)
    left, right = _matcher_pair(left, right, colour)
    return _iterate_grid(left, right, grid, 3 if colour else 1)


def _raw_disparity(left, right, matcher, n_channels):
    """The matcher alone (speckleWindowSize 0): StereoSGBM's output before its speckle step."""
    return _create_matcher(matcher, n_channels, with_speckles=False).compute(left, right)


def _iterate_grid(left, right, grid, n_channels):
    speckle_settings = _combinations(grid, SPECKLE_PARAMETERS)
    for matcher in _combinations(grid, MATCHER_PARAMETERS):
        raw = _raw_disparity(left, right, matcher, n_channels)
        for speckle in speckle_settings:
            params = _ordered({**matcher, **speckle})
            yield params, _filter_speckles(raw, params)


# ---------------------------------------------------------------------------------------------------------
# points


@numba.njit(cache=True, nogil=True)
def _reproject_kernel(disparity, q, lowest_invalid, depth_cut):
    """Valid pixels within the cut: flat indices int64 (N,) and float32 (N, 3) points.

    ``[x', y', z', w'] = Q [x, y, d / 16, 1]`` in float64, each row as ``q[i, 3] + q[i, 0] x + q[i, 1] y +
    q[i, 2] d`` (zero entries skipped, terms added in that order); the point is ``[x', y', z'] / w'``.
    """
    height, width = disparity.shape
    pixels = np.empty(height * width, dtype=np.int64)
    points = np.empty((height * width, 3), dtype=np.float32)
    coords = np.empty(3)
    values = np.empty(4)
    n = 0
    for row in range(height):
        for col in range(width):
            d = disparity[row, col]
            if d <= lowest_invalid or d <= 0:
                continue
            coords[0], coords[1], coords[2] = col, row, d / 16.0
            for i in range(4):
                acc = q[i, 3]
                for j in range(3):
                    if q[i, j] != 0.0:
                        acc += q[i, j] * coords[j]
                values[i] = acc
            z = values[2] / values[3]
            if not (z > 0.0 and z <= depth_cut):
                continue
            pixels[n] = row * width + col
            points[n, 0] = values[0] / values[3]
            points[n, 1] = values[1] / values[3]
            points[n, 2] = z
            n += 1
    return pixels[:n].copy(), points[:n].copy()


def _camera_points(disparity, camera, depth_cut, min_disparity):
    """Flat pixel indices int64 (N,) and float32 (N, 3) camera points of :func:`disparity_to_points`."""
    disparity = np.asarray(disparity)
    if disparity.ndim != 2 or disparity.dtype != np.int16:
        raise InputError(f"disparity must be an int16 (H, W) array, got {disparity.dtype} {disparity.shape}")
    q = camera.reprojection_matrix()  # raises InputError without a positive baseline
    return _reproject_kernel(np.ascontiguousarray(disparity), q, (min_disparity - 1) * DISP_SCALE,
                             float(depth_cut))


def disparity_to_points(disparity, camera, depth_cut=8.0, *, min_disparity=0):
    """Camera-frame points of the valid pixels of a StereoSGBM disparity map.

    Parameters
    ----------
    disparity : int16 (H, W), 1/16 pixel, as StereoSGBM returns it.
    camera : :class:`octotune.dataset.Camera` of the pair (its ``reprojection_matrix()`` Q is used).
    depth_cut : float, metres; points with ``0 < Z <= depth_cut`` (Z along the principal axis) are kept.
    min_disparity : the matcher's ``min_disparity``; ``(min_disparity - 1) * 16`` marks invalid pixels.

    Returns
    -------
    float32 (N, 3) points (x right, y down, z forward, metres) in row-major pixel order: ``[X, Y, Z] =
    [x', y', z'] / w'`` with ``[x', y', z', w'] = Q [x, y, d / 16, 1]`` in float64 (``cv2.reprojectImageTo3D``'s
    math, in double precision), the cut applied to the float64 Z.  Pixels with an invalid or non-positive
    disparity give no point.
    """
    return _camera_points(disparity, camera, depth_cut, min_disparity)[1]


def _check_pose(pose, what="pose"):
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)) or not np.allclose(pose[3], [0, 0, 0, 1]):
        raise InputError(f"{what}: expected a finite 4x4 transform with last row [0 0 0 1]")
    return pose


def _as_points(points):
    """float32 or float64 C-contiguous (N, 3) array of ``points`` (other dtypes become float64)."""
    points = np.asarray(points)
    if points.dtype not in (np.float32, np.float64):
        points = points.astype(np.float64)
    return np.ascontiguousarray(points.reshape(-1, 3))


@numba.njit(cache=True, nogil=True)
def _transform_kernel(points, pose):
    out = np.empty((points.shape[0], 3), dtype=np.float32)
    for n in range(points.shape[0]):
        x, y, z = np.float64(points[n, 0]), np.float64(points[n, 1]), np.float64(points[n, 2])
        for i in range(3):
            out[n, i] = pose[i, 0] * x + pose[i, 1] * y + pose[i, 2] * z + pose[i, 3]
    return out


def to_world(points, T_wc):
    """Points (N, 3) from the camera frame to the world frame by the camera-to-world pose.

    ``T_wc`` is float64 (4, 4); ``R p + t`` is evaluated in float64 and returned as float32 (N, 3).
    """
    return _transform_kernel(_as_points(points), _check_pose(T_wc))


def _check_voxel_size(voxel_size):
    if isinstance(voxel_size, (bool, np.bool_)) or not isinstance(voxel_size, numbers.Real) or \
            not (math.isfinite(voxel_size) and voxel_size > 0):
        raise InputError(f"voxel_size must be a positive number of metres, got {voxel_size!r}")
    return float(voxel_size)


def voxel_filter(points, voxel_size=0.1):
    """Open3D's voxel filter (``PointCloud.voxel_down_sample``): the centroid of every occupied cell.

    Parameters
    ----------
    points : float (N, 3), metres; given to Open3D as float64 (float32 input converts exactly).
    voxel_size : cell edge in metres, positive.

    Returns
    -------
    float32 (M, 3) centroids, sorted lexicographically (x, then y, then z), so that the same input gives
    the same bytes (Open3D's own order is its hash map's).  Open3D anchors the grid at the cloud's minimum
    bound minus half a voxel, ``anchor = points.min(axis=0) - voxel_size / 2``, and a point's cell is
    ``floor((p - anchor) / voxel_size)`` in float64: unlike PCL's origin-anchored ``VoxelGrid``, the cells
    depend on the cloud's extent.  This is the design's documented choice (DESIGN.md, point clouds).
    Each centroid is Open3D's float64 sum in input order divided by the count, then rounded to float32;
    another input order may change the last bits.  Empty input gives a (0, 3) array.

    Raises InputError for a non-positive voxel_size, points not (N, 3), non-finite points, or a cloud so
    wide that Open3D's int cell indices would overflow.
    """
    voxel_size = _check_voxel_size(voxel_size)
    points = np.asarray(points, dtype=np.float64)
    if points.size == 0:
        return np.zeros((0, 3), dtype=np.float32)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"voxel_filter: expected points of shape (N, 3), got {points.shape}")
    if not np.isfinite(points).all():      # Open3D's bounds would skip NaN and its cells overflow
        raise InputError("voxel_filter: points must be finite")
    cloud = o3d.geometry.PointCloud()
    cloud.points = o3d.utility.Vector3dVector(np.ascontiguousarray(points))   # ~20% cheaper than the ctor
    try:
        centroids = np.asarray(cloud.voxel_down_sample(voxel_size).points, dtype=np.float32)
    except RuntimeError as error:
        if "too small" not in str(error):
            raise
        # Open3D's test: voxel_size * INT_MAX < the anchored grid's widest extent (C int cell indices).
        extent = float(np.max(points.max(axis=0) - points.min(axis=0)))
        raise InputError(f"voxel_filter: cloud extent {extent:.6g} m is too wide for voxel_size {voxel_size} "
                         f"(Open3D's int cell index would overflow)") from None
    order = np.lexsort((centroids[:, 2], centroids[:, 1], centroids[:, 0]))   # last key is the primary one
    return np.ascontiguousarray(centroids[order])


# ---------------------------------------------------------------------------------------------------------
# images and keyframes


def _read_image(path):
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such image file")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(f"{path}: not a readable image")
    if image.dtype != np.uint8:
        raise InputError(f"{path}: expected an 8-bit image, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


def load_pair(left_path, right_path):
    """Read a rectified pair as uint8 (H, W) grey or (H, W, 3) BGR images.

    Raises InputError naming the file for a missing or unreadable image, or for a pair whose sizes differ.
    """
    left, right = _read_image(left_path), _read_image(right_path)
    if left.shape[:2] != right.shape[:2]:
        raise InputError(f"{right_path}: size {right.shape[1]}x{right.shape[0]} differs from the left image "
                         f"{left_path} ({left.shape[1]}x{left.shape[0]})")
    return left, right


def _speckle_list(speckle_grid):
    """(speckle_window_size, speckle_range) pairs from a dict of lists or an iterable of pairs."""
    if isinstance(speckle_grid, dict):
        grid = _check_grid(speckle_grid, SPECKLE_PARAMETERS)
        return [(s["speckle_window_size"], s["speckle_range"]) for s in _combinations(grid, SPECKLE_PARAMETERS)]
    pairs = []
    for item in speckle_grid:
        if np.ndim(item) != 1 or len(item) != 2:
            raise InputError(f"speckle setting must be (speckle_window_size, speckle_range), got {item!r}")
        pairs.append((_check_value("speckle_window_size", item[0]), _check_value("speckle_range", item[1])))
    if not pairs or len(set(pairs)) != len(pairs):
        raise InputError(f"speckle settings must be non-empty and distinct, got {pairs}")
    return pairs


def keyframe_clouds(pairs, poses, camera, matcher_params, speckle_grid, *, depth_cut=8.0, voxel_size=0.1,
                    colour=False, frame_names=None):
    """World-frame, voxel-filtered scans of every keyframe for one matcher setting and its speckle variants.

    Parameters
    ----------
    pairs : iterable of (left, right) uint8 images (grey or BGR) or of (left_path, right_path).
    poses : sequence of float64 (4, 4) camera-to-world poses T_wc, one per pair, or an array (K, 4, 4).
    camera : :class:`octotune.dataset.Camera`; image size must match it, baseline must be positive.
    matcher_params : dict of MATCHER_PARAMETERS (one value each; missing ones from DEFAULT_PARAMETERS).
    speckle_grid : dict {speckle_window_size: [...], speckle_range: [...]} or iterable of (d_w, d_v) pairs.
    depth_cut, voxel_size : metres (see :func:`disparity_to_points`, :func:`voxel_filter`).
    colour : match BGR images (N_c = 3).
    frame_names : optional names of the frames for messages (default: the left image path or "keyframe i").

    Returns
    -------
    dict (speckle_window_size, speckle_range) -> list of scans, one per keyframe in order; a scan is
    ``(origin, points)``: float64 (3,) camera centre in the world frame and float32 (N, 3) world points.
    A frame left empty by the depth cut warns (:class:`EmptyCloudWarning`) and keeps an empty (0, 3) scan.
    """
    camera.reprojection_matrix()  # fail early on a calibration without a positive baseline
    voxel_size = _check_voxel_size(voxel_size)
    matcher = check_params(matcher_params, MATCHER_PARAMETERS)
    speckles = _speckle_list(speckle_grid)
    poses = list(poses)
    names = None if frame_names is None else list(frame_names)
    if names is not None and len(names) != len(poses):
        raise InputError(f"{len(names)} frame names but {len(poses)} poses")
    scans = {s: [] for s in speckles}
    count = 0
    for index, pair in enumerate(pairs):
        if index >= len(poses):
            raise InputError(f"more image pairs than poses ({len(poses)})")
        try:
            left, right = pair
        except (TypeError, ValueError):
            raise InputError(f"keyframe {index}: expected a (left, right) pair, got {type(pair).__name__}") \
                from None
        if isinstance(left, (str, Path)):
            name = str(left)
            left, right = load_pair(left, right)
        else:
            name = f"keyframe {index}"
        if names is not None:
            name = names[index]
        left, right = _matcher_pair(left, right, colour, name)
        if left.shape[:2] != (camera.height, camera.width):
            raise InputError(f"{name}: image is {left.shape[1]}x{left.shape[0]} but the camera is "
                             f"{camera.width}x{camera.height}")
        pose = _check_pose(poses[index], f"{name}: pose")
        origin = pose[:3, 3].copy()
        raw = _raw_disparity(left, right, matcher, 3 if colour else 1)
        # Speckle filtering only paints pixels invalid, so each variant's points are a subset of the
        # unfiltered map's: reproject and transform once, then select per variant.  float64 once here,
        # as voxel_filter would convert each selection (exact: the values are float32).
        pixels, points = _camera_points(raw, camera, depth_cut, matcher["min_disparity"])
        world = to_world(points, pose).astype(np.float64)
        invalid = (matcher["min_disparity"] - 1) * DISP_SCALE
        for key in speckles:
            filtered = _filter_speckles(raw, {**matcher, "speckle_window_size": key[0], "speckle_range": key[1]})
            keep = filtered.ravel()[pixels] != invalid
            if not keep.any():
                warnings.warn(f"{name}: no point within {depth_cut} m (speckle_window_size {key[0]}, "
                              f"speckle_range {key[1]}); keeping an empty scan", EmptyCloudWarning,
                              stacklevel=2)
            # np.compress is world[keep], ~4x faster than boolean indexing of (N, 3) rows
            scans[key].append((origin, voxel_filter(np.compress(keep, world, axis=0), voxel_size)))
        count += 1
    if count != len(poses):
        raise InputError(f"{count} image pairs but {len(poses)} poses")
    return scans


# ---------------------------------------------------------------------------------------------------------
# validation on a real pair


def motorcycle_pair():
    """The Middlebury 2014 "Motorcycle" pair shipped (offline) with scikit-image, at its size 741x500.

    Returns uint8 (500, 741, 3) BGR left and right images and float32 (500, 741) ground-truth disparity in
    pixels (non-finite where unknown; its maximum is about 60 px, so ``num_disparities`` 64 covers it).
    """
    from skimage import data

    left, right, gt = data.stereo_motorcycle()
    return (np.ascontiguousarray(left[:, :, ::-1]), np.ascontiguousarray(right[:, :, ::-1]),
            np.asarray(gt, dtype=np.float32))


def bad_pixel_rate(disparity, gt, threshold=2.0, *, min_disparity=0):
    """Middlebury's bad-``threshold`` rate: share of ground-truth pixels the disparity gets wrong.

    Parameters
    ----------
    disparity : int16 (H, W), 1/16 pixel (StereoSGBM's output).
    gt : float (H, W) ground-truth disparity in pixels; only finite, positive values count.
    threshold : pixels.
    min_disparity : the matcher's; values below ``min_disparity * 16`` are invalid and count as bad.

    Returns
    -------
    float in [0, 1]: (|d/16 - gt| > threshold or d invalid) over pixels with valid ground truth; NaN if none.
    """
    disparity, gt = np.asarray(disparity), np.asarray(gt, dtype=np.float64)
    if disparity.shape != gt.shape:
        raise InputError(f"disparity shape {disparity.shape} differs from ground truth shape {gt.shape}")
    known = np.isfinite(gt) & (gt > 0)
    if not known.any():
        return float("nan")
    d = disparity[known].astype(np.float64)
    bad = (d < min_disparity * DISP_SCALE) | (np.abs(d / DISP_SCALE - gt[known]) > threshold)
    return float(bad.mean())
