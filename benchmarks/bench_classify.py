"""Benchmark: classified (cloud set, setting) pairs per second per core.

A synthetic but realistic map: a tetromino of boxes on the ground, camera centres on a 2.96 m circle
around it looking at its centre, rays to points on the boxes (with depth noise), the ground and a few
outliers, 4 m max range.  Each voxel's hit and miss counts give its log-odds for any (p_hit, p_miss,
clamping) setting.  Prints, for a demo-size (V ~ 20k) and a paper-size (V ~ 150k) map: the one-off
cost per cloud set (ground truth, Classifier), the cost of one setting, of batches of settings, and
whether a data set's 80,000 evaluations (1600 cloud sets x 50 settings) fit in 5 CPU-minutes, and
the optimisation's form: each map at its 9 AUC thresholds.

Run: ``.venv/bin/python benchmarks/bench_classify.py``.  The kernel is single-threaded, so CPU time is
the per-core figure.
"""

from __future__ import annotations

import time

import numpy as np

from octotune.classify import Classifier
from octotune.dataset import ZED_HD720, Box, Camera, DatasetInfo, Ground
from octotune.groundtruth import KEY_ORIGIN, ground_truth_occupied_keys, pack_keys, unpack_keys
from octotune.logodds import logodds

RES = 0.1
MAX_RANGE = 4.0
CLOUD_SETS, SETTINGS_PER_CLOUD_SET = 1600, 50
BUDGET_S = 300.0


def box_scene() -> DatasetInfo:
    """Four 0.4 m boxes in a T on the ground (y = 1 m, y down), centred 2.96 m in front of the start."""
    centres = [(-0.4, 0.8, 2.96), (0.0, 0.8, 2.96), (0.4, 0.8, 2.96), (0.0, 0.8, 3.36)]
    boxes = tuple(Box(np.array(c), np.full(3, 0.4), np.eye(3)) for c in centres)
    return DatasetInfo("bench", "building", "voronoi", "T", Camera(**ZED_HD720),
                       Ground(np.array([0.0, -1.0, 0.0]), 1.0), boxes)


def synthetic_map(info, n_views, points_per_view, seed=0):
    """Keys (V, 3) uint16 and per-voxel (hits, misses) int32 (V,) from rays cast on the box scene."""
    rng = np.random.default_rng(seed)
    target = np.array([0.0, 0.8, 3.1])
    angles = np.linspace(0.0, 2 * np.pi, n_views, endpoint=False)   # the paper's 2.96 m circle
    hits, misses = [], []
    for a in angles:
        origin = target + 2.96 * np.array([np.sin(a), 0.0, -np.cos(a)]) - np.array([0.0, 0.8, 0.0])
        # Targets: box surfaces (60 %), ground (30 %), outliers (10 %: mismatched disparities).
        n_box, n_ground = int(0.6 * points_per_view), int(0.3 * points_per_view)
        centre = np.stack([b.center for b in info.boxes])[rng.integers(len(info.boxes), size=n_box)]
        local = rng.uniform(-0.2, 0.2, size=(n_box, 3))
        face = rng.integers(3, size=n_box)
        local[np.arange(n_box), face] = np.sign(local[np.arange(n_box), face]) * 0.2
        surface = centre + local
        ground = np.column_stack([rng.uniform(-4, 4, n_ground), np.full(n_ground, 0.999),
                                  rng.uniform(-1, 7, n_ground)])
        outliers = target + rng.normal(0, 1.5, size=(points_per_view - n_box - n_ground, 3))
        points = np.concatenate([surface, ground, outliers])
        ray = points - origin
        length = np.linalg.norm(ray, axis=1)
        points = points + ray / length[:, None] * rng.normal(0, 0.03, len(points))[:, None]   # depth noise
        keep = length <= MAX_RANGE
        ray, length, points = ray[keep], length[keep], points[keep]
        hits.append(pack_keys(np.floor(points / RES).astype(np.int64) + KEY_ORIGIN))
        steps = np.arange(0.0, 1.0, RES / 2 / MAX_RANGE)          # dense samples along each ray
        along = origin + ray[:, None, :] * steps[None, :, None]
        along = along[(steps[None, :] * length[:, None]) < length[:, None] - RES]
        misses.append(np.unique(pack_keys(np.floor(along / RES).astype(np.int64) + KEY_ORIGIN)))
    hit_codes, hit_n = np.unique(np.concatenate(hits), return_counts=True)
    miss_codes, miss_n = np.unique(np.concatenate(misses), return_counts=True)
    codes = np.union1d(hit_codes, miss_codes)
    h = np.zeros(len(codes), np.int32)
    m = np.zeros(len(codes), np.int32)
    h[np.searchsorted(codes, hit_codes)] = hit_n
    m[np.searchsorted(codes, miss_codes)] = miss_n
    return unpack_keys(codes), h, m


def settings_log_odds(hits, misses, n_settings, seed=1):
    """log_odds float32 (V, S) and p_t (S,) for random OctoMap settings in Table 2's ranges."""
    rng = np.random.default_rng(seed)
    p_hit = rng.uniform(0.55, 0.95, n_settings)
    p_miss = rng.uniform(0.05, 0.45, n_settings)
    p_min = rng.uniform(0.02, 0.2, n_settings)
    p_max = rng.uniform(0.8, 0.98, n_settings)
    p_t = rng.uniform(0.3, 0.9, n_settings)
    lo = hits[:, None] * logodds(p_hit)[None] + misses[:, None] * logodds(p_miss)[None]
    return np.clip(lo, logodds(p_min), logodds(p_max)).astype(np.float32), p_t


def cpu(fn, repeat):
    start = time.process_time()
    for _ in range(repeat):
        out = fn()
    return (time.process_time() - start) / repeat, out


def main():
    info = box_scene()
    gt_s, gt = cpu(lambda: ground_truth_occupied_keys(info, RES), 20)
    print(f"ground truth: {len(gt)} occupied voxels, {gt_s * 1e3:.2f} ms (once per data set)")
    clf_warm = None
    for name, views, points in (("demo", 6, 800), ("paper", 48, 6000)):
        keys, hits, misses = synthetic_map(info, views, points)
        clf_s, clf = cpu(lambda: Classifier(keys, info, RES, occupied_keys=gt), 5)
        if clf_warm is None:                                     # compile / load the numba cache
            clf.counts_from_log_odds(np.zeros(len(keys), np.float32), 0.5)
            clf_warm = True
        lo1, pt1 = settings_log_odds(hits, misses, 1)
        occupied_share = np.mean(lo1[:, 0] >= logodds(pt1[0]))
        print(f"\n{name}: V = {len(keys)} voxels, {np.sum(clf.labels_ == 1)} GT-occupied, "
              f"{occupied_share:.1%} occupied at a random setting; Classifier {clf_s * 1e3:.1f} ms per cloud set")
        one_s, _ = cpu(lambda: clf.counts_from_log_odds(lo1[:, 0], pt1[0]), 200)
        print(f"  single setting: {one_s * 1e6:8.1f} us  -> {1 / one_s:10.0f} pairs/s/core")
        batch_rate = None
        for n_settings in (50, 250):
            lo, pt = settings_log_odds(hits, misses, n_settings)
            batch_s, _ = cpu(lambda: clf.counts_from_log_odds(lo, pt), 10)
            rate = n_settings / batch_s
            batch_rate = batch_rate or rate
            print(f"  batch of {n_settings:4d}:  {batch_s * 1e3:8.2f} ms  -> {rate:10.0f} pairs/s/core")
        lo, pt = settings_log_odds(hits, misses, 50)
        grid = np.linspace(0.12, 0.97, 9)[None, :].repeat(50, axis=0)          # 9 AUC thresholds each
        auc_s, _ = cpu(lambda: clf.counts_from_log_odds(lo, grid), 10)
        print(f"  50 maps x 9 thresholds (S, T) form: {auc_s * 1e3:6.2f} ms -> {450 / auc_s:10.0f} "
              f"classifications/s/core")
        total = CLOUD_SETS * (clf_s + SETTINGS_PER_CLOUD_SET / batch_rate) + gt_s
        verdict = "fits" if total < BUDGET_S else "does NOT fit"
        print(f"  80,000 evaluations ({CLOUD_SETS} Classifiers + batches of {SETTINGS_PER_CLOUD_SET}): "
              f"{total:.1f} CPU-s -> {verdict} in {BUDGET_S:.0f} CPU-s")


if __name__ == "__main__":
    main()
