"""Benchmark of the point cloud stage (octotune.stereo): prints a small table.

    .venv/bin/python benchmarks/bench_stereo.py [--quick]

1. Matcher calls per frame for Table 1's grid, factored (one StereoSGBM call per matcher setting) against
   one call per parameter set.
2. Measured wall time of the factored path against direct StereoSGBM calls on one frame over a sub-grid
   (2 matcher settings, B_s 3 and 15, x all 10 speckle variants), outputs checked identical, extrapolated to
   the full grid (the full grid is 80 such sub-grids; B_s 3 and 15 bracket the matcher's cost).
3. CPU seconds per keyframe per matcher setting (matcher + 10 speckle variants -> world-frame voxel-filtered
   scans, ``keyframe_clouds``) at 1280x720 and 640x360, split into the StereoSGBM call (speckleWindowSize
   0), its 10 ``filterSpeckles``, reprojection + depth cut, world transform, and the 10 selections + Open3D
   voxel filters; then the DESIGN budget "CPU outside the SGBM calls under 50 % of theirs", read two ways:
   everything but the matcher call against the call, and everything but StereoSGBM's own work (call +
   speckle filters, which one direct StereoSGBM call would do internally) against that work.  The parts
   are timed separately on the same frame; their sum is checked against the whole stage.  CPU time (all
   threads), not wall time, so a busy machine distorts it less.
4. Bad-2.0 rate on the Middlebury motorcycle pair: Table 1's middle values and the best of a small grid.

Frames: the motorcycle pair (real texture) resized to each size; resizing scales its disparities by
1280/741, which only matters for timing through the fixed num_disparities 80 of Table 1.
``--quick`` measures at 640x360 only and with fewer repetitions (best of 2 instead of 3).
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
import open3d as o3d

from octotune import MATCHER_PARAMETERS, SPECKLE_PARAMETERS, params, stereo
from octotune.dataset import ZED_HD720, Camera

#: Table 1 of the paper.
TABLE1 = {"min_disparity": {"min": 0, "max": 0}, "num_disparities": {"min": 80, "max": 80},
          "block_size": {"min": 3, "max": 15, "step": 4}, "disp12_max_diff": {"min": 0, "max": 1, "step": 1},
          "pre_filter_cap": {"min": 10, "max": 50, "step": 10},
          "uniqueness_ratio": {"min": 5, "max": 35, "step": 10},
          "speckle_window_size": {"min": 200, "max": 1000, "step": 200},
          "speckle_range": {"min": 1, "max": 2, "step": 1}, "mode": [True]}


def frame(width, height):
    """The motorcycle pair resized to width x height (BGR uint8)."""
    left, right, _ = stereo.motorcycle_pair()
    return tuple(cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA if width < img.shape[1]
                            else cv2.INTER_LINEAR) for img in (left, right))


def best_of(seconds_fn, repeats):
    return min(seconds_fn() for _ in range(repeats))


def timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def factoring_ratio(grid, left, right, repeats):
    """Wall and CPU seconds (factored, direct, factored, direct) over ``grid`` on one frame, and the number
    of parameter sets; raises if any output differs."""
    sets = stereo.grid_combinations(grid)

    def factored():
        return [d for _, d in stereo.sgbm_grid(left, right, grid)]

    def direct():
        return [stereo.sgbm(left, right, p) for p in sets]

    for a, b in zip(factored(), direct(), strict=True):
        if not np.array_equal(a, b):
            raise SystemExit("factored and direct disparities differ")
    return (best_of(lambda: timed(factored), repeats), best_of(lambda: timed(direct), repeats),
            best_of(lambda: cpu(factored), repeats), best_of(lambda: cpu(direct), repeats), len(sets))


def keyframe_seconds(width, height, matcher, grid, repeats):
    """CPU seconds of one keyframe for one matcher setting and its speckle variants, by part.

    Returns a dict: ``whole`` (keyframe_clouds), ``call`` (the StereoSGBM call), ``speckles`` (its 10
    filterSpeckles), ``points`` (reprojection + depth cut), ``world`` (transform), ``voxels`` (10 selections
    + Open3D voxel filters), ``open3d`` (the 10 ``voxel_down_sample`` calls alone, part of ``voxels``),
    and ``n_points`` / ``n_voxels`` (mean over the variants) for scale.
    """
    left, right = frame(width, height)
    left, right = (cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) for img in (left, right))   # as the stage matches
    camera = Camera(**ZED_HD720).scaled(width, height)
    speckle_keys = stereo._speckle_list({k: grid[k] for k in SPECKLE_PARAMETERS})
    speckles = [{**matcher, "speckle_window_size": w, "speckle_range": r} for w, r in speckle_keys]

    def stage():
        return stereo.keyframe_clouds([(left, right)], [np.eye(4)], camera, matcher, speckle_keys)

    scans = stage()                                                  # numba cache load, Open3D warm-up
    raw = stereo._raw_disparity(left, right, matcher, 1)
    filtered = [stereo._filter_speckles(raw, s) for s in speckles]
    pixels, points = stereo._camera_points(raw, camera, 8.0, matcher["min_disparity"])
    world = stereo.to_world(points, np.eye(4)).astype(np.float64)
    invalid = (matcher["min_disparity"] - 1) * stereo.DISP_SCALE
    keeps = [f.ravel()[pixels] != invalid for f in filtered]

    def voxels():
        return [stereo.voxel_filter(np.compress(keep, world, axis=0)) for keep in keeps]   # as the stage

    clouds = [o3d.geometry.PointCloud(o3d.utility.Vector3dVector(world[keep])) for keep in keeps]

    out = {"whole": best_of(lambda: cpu(stage), repeats),
           "call": best_of(lambda: cpu(lambda: stereo._raw_disparity(left, right, matcher, 1)), repeats),
           "speckles": best_of(lambda: cpu(lambda: [stereo._filter_speckles(raw, s) for s in speckles]),
                               repeats),
           "points": best_of(lambda: cpu(lambda: stereo._camera_points(raw, camera, 8.0, 0)), repeats),
           "world": best_of(lambda: cpu(lambda: stereo.to_world(points, np.eye(4)).astype(np.float64)),
                            repeats),
           "voxels": best_of(lambda: cpu(voxels), repeats),
           "open3d": best_of(lambda: cpu(lambda: [c.voxel_down_sample(0.1) for c in clouds]), repeats),
           "n_points": float(np.mean([k.sum() for k in keeps])),
           "n_voxels": float(np.mean([len(v) for _, v in (scan[0] for scan in scans.values())]))}
    return out


def _outside_call(t):
    """CPU seconds outside the StereoSGBM call: speckle filters, points, world transform, voxel filters."""
    return t["speckles"] + t["points"] + t["world"] + t["voxels"]


def cpu(fn):
    start = time.process_time()
    fn()
    return time.process_time() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="640x360 only, fewer repetitions")
    args = parser.parse_args(argv)
    repeats = 2 if args.quick else 3

    grid = params.point_cloud_grid(TABLE1)
    n_sets = len(params.cloud_sets(grid))
    n_matcher = len(params.matcher_settings(grid))
    print("octotune.stereo benchmark" + (" (--quick)" if args.quick else ""))
    print(f"{'what':58s} {'value':>14s}")
    print(f"{'Table 1 parameter sets per frame':58s} {n_sets:>14d}")
    print(f"{'StereoSGBM calls per frame, direct':58s} {n_sets:>14d}")
    print(f"{'StereoSGBM calls per frame, factored':58s} {n_matcher:>14d}")

    sizes = [(640, 360)] if args.quick else [(1280, 720), (640, 360)]
    for width, height in sizes:
        left, right = frame(width, height)
        sub = {**grid, "block_size": [3, 15], "disp12_max_diff": [1], "pre_filter_cap": [30],
               "uniqueness_ratio": [15]}
        fact, direct, fact_cpu, direct_cpu, count = factoring_ratio(sub, left, right, repeats)
        scale = n_sets / count
        print(f"{f'{width}x{height} sub-grid ({count} sets, identical): factored wall s':58s} {fact:>14.3f}")
        print(f"{f'{width}x{height} sub-grid: direct wall s':58s} {direct:>14.3f}")
        print(f"{f'{width}x{height} sub-grid: factored / direct CPU s':58s} {fact_cpu:>6.3f} / {direct_cpu:>6.3f}")
        print(f"{f'{width}x{height} speed-up, factored vs direct (wall; CPU)':58s} "
              f"{direct / fact:>5.1f}x; {direct_cpu / fact_cpu:>4.1f}x")
        print(f"{f'{width}x{height} full grid per frame, factored wall s (extrapolated)':58s} {fact * scale:>14.1f}")
        print(f"{f'{width}x{height} full grid per frame, direct wall s (extrapolated)':58s} {direct * scale:>14.1f}")

    # Table 1's block sizes bracket the matcher's cost (B_s 3 is the cheapest call); the other matcher
    # parameters at their middle values.  The paper-scale share is the sum over these settings.
    for width, height in sizes:
        total = dict.fromkeys(("call", "speckles", "points", "world", "voxels", "open3d"), 0.0)
        for block in grid["block_size"]:
            matcher = {k: stereo.DEFAULT_PARAMETERS[k] for k in MATCHER_PARAMETERS} | {"block_size": block}
            t = keyframe_seconds(width, height, matcher, grid, repeats)
            for k in total:
                total[k] += t[k]
            rows = [("CPU s, keyframe_clouds (1 setting, 10 variants)", f"{t['whole']:.3f}"),
                    ("  sum of the parts below", f"{t['call'] + _outside_call(t):.3f}"),
                    ("  StereoSGBM call (speckleWindowSize 0)", f"{t['call']:.3f}"),
                    ("  10 filterSpeckles", f"{t['speckles']:.3f}"),
                    ("  reprojection + depth cut", f"{t['points']:.3f}"),
                    ("  world transform", f"{t['world']:.3f}"),
                    ("  10 selections + Open3D voxel filters", f"{t['voxels']:.3f}"),
                    ("    of which voxel_down_sample calls alone", f"{t['open3d']:.3f}"),
                    ("  points per variant (mean) -> voxels", f"{t['n_points']:.0f} -> {t['n_voxels']:.0f}"),
                    ("  non-SGBM CPU / SGBM call CPU", f"{_outside_call(t) / t['call']:.0%}")]
            for what, value in rows:
                print(f"{f'{width}x{height} bs{block} {what}':58s} {value:>14s}")
        print(f"{f'{width}x{height} Table 1 block sizes: non-SGBM CPU / SGBM call':58s} "
              f"{_outside_call(total) / total['call']:>14.0%}")
        print(f"{f'{width}x{height}   (budget under 50%) of which voxel step':58s} "
              f"{total['voxels'] / total['call']:>14.0%}")
        print(f"{f'{width}x{height}   of which voxel_down_sample calls alone':58s} "
              f"{total['open3d'] / total['call']:>14.0%}")
        ours, sgbm_work = total["points"] + total["world"] + total["voxels"], total["call"] + total["speckles"]
        print(f"{f'{width}x{height}   points+world+voxels / (call + filterSpeckles)':58s} {ours / sgbm_work:>14.0%}")

    left, right, gt = stereo.motorcycle_pair()
    default = {"num_disparities": 64, "block_size": 7, "disp12_max_diff": 1, "pre_filter_cap": 30,
               "uniqueness_ratio": 15, "speckle_window_size": 200, "speckle_range": 2, "mode": True}
    small = {**{k: [v] for k, v in default.items()}, "block_size": [3, 5, 7, 11],
             "uniqueness_ratio": [5, 15], "speckle_window_size": [200, 1000]}
    rate = stereo.bad_pixel_rate(stereo.sgbm(left, right, default), gt)
    best_rate, best = min(((stereo.bad_pixel_rate(d, gt), p) for p, d in stereo.sgbm_grid(left, right, small)),
                          key=lambda item: item[0])
    tag = params.cloud_set_id(best)
    print(f"{'motorcycle 741x500 bad-2.0, default (bs7 dm1 c30 ru15 dw200 dv2)':58s} {rate:>14.4f}")
    print(f"{f'motorcycle bad-2.0, best of {len(stereo.grid_combinations(small))} ({tag})':58s} {best_rate:>14.4f}")


if __name__ == "__main__":
    main()
