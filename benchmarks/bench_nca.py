"""Time one NCA fit on a paper-sized table: 80,000 (cloud set, OctoMap setting) rows x 11 parameters.

The table imitates the reduction table of one dataset: the six varying StereoSGBM parameters on the
Table 1 grid (small effect on the metric), the five OctoMap parameters on the Table 2 grid (larger
effect), a TPR-like response in [0, 1] with noise.  Prints wall and CPU seconds and the weights.

    .venv/bin/python benchmarks/bench_nca.py [--rows 80000] [--solver sgd] [--max-iter N] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from octotune.nca import NCAFeatureSelection

POINT_CLOUD_GRID = {  # Table 1, varying parameters only
    "block_size": [3, 7, 11, 15],
    "disp12_max_diff": [0, 1],
    "pre_filter_cap": [10, 20, 30, 40, 50],
    "uniqueness_ratio": [5, 15, 25, 35],
    "speckle_window_size": [200, 400, 600, 800, 1000],
    "speckle_range": [1, 2],
}
P_HIGH = np.array([0.5, 0.62, 0.74, 0.86, 0.98])  # p_max, p_hit (Table 2)
P_LOW = np.array([0.02, 0.14, 0.26, 0.38])  # p_miss, p_min (Table 2)


def synthetic_reduction_table(n_rows, seed):
    """(X (n, 11) float64, y (n,) float64 in [0, 1], names): random (cloud set, OctoMap setting) pairs."""
    rng = np.random.default_rng(seed)
    columns = {name: rng.choice(values, n_rows).astype(np.float64) for name, values in POINT_CLOUD_GRID.items()}
    columns["p_max"] = rng.choice(P_HIGH, n_rows)
    columns["p_hit"] = rng.choice(P_HIGH, n_rows)
    columns["p_miss"] = rng.choice(P_LOW, n_rows)
    columns["p_min"] = rng.choice(P_LOW, n_rows)
    # p_t from p_min to p_max in steps of 0.12 (integer step counts, as the grid builder does).
    n_steps = np.floor((columns["p_max"] - columns["p_min"]) / 0.12 + 1e-9).astype(int)
    columns["p_t"] = columns["p_min"] + 0.12 * rng.integers(0, n_steps + 1)
    # TPR-like: high when hits outweigh misses and the threshold is low; point cloud parameters shift it a
    # little (noisier clouds: small block size, low uniqueness ratio).
    logit = (6.0 * (columns["p_hit"] - 0.7) - 4.0 * (0.4 - columns["p_miss"]) - 7.0 * (columns["p_t"] - 0.5)
             + 2.0 * (columns["p_max"] - 0.75) - 2.0 * (columns["p_min"] - 0.2)
             + 0.15 * (columns["block_size"] - 9) / 6 - 0.1 * (columns["uniqueness_ratio"] - 20) / 15
             + 0.05 * (columns["speckle_window_size"] - 600) / 400)
    y = 1.0 / (1.0 + np.exp(-logit)) + 0.03 * rng.normal(size=n_rows)
    names = list(columns)
    return np.column_stack([columns[name] for name in names]), np.clip(y, 0.0, 1.0), names


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=80_000)
    parser.add_argument("--solver", default="sgd")
    parser.add_argument("--max-iter", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    X, y, names = synthetic_reduction_table(args.rows, args.seed)
    # Compile the kernels on a tiny table first so that the timing is of the fit, not of numba.
    NCAFeatureSelection(solver=args.solver, max_iter=2).fit(X[:50], y[:50])
    model = NCAFeatureSelection(solver=args.solver, max_iter=args.max_iter)
    wall, cpu = time.perf_counter(), time.process_time()
    model.fit(X, y)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"NCA fit: {args.rows} rows x {X.shape[1]} features, solver={model.solver_}, "
          f"{model.n_iter_} iterations: {wall:.1f} s wall, {cpu:.1f} s CPU")
    print(f"objective: first {model.loss_curve_[:50].mean():.5f}, last {model.loss_curve_[-50:].mean():.5f} "
          "(mean of 50 minibatch values)")
    print(f"{'parameter':<22}{'|w|':>8}{'|w|/max':>9}")
    for name, raw, normalized in zip(names, model.feature_weights_, model.normalized_weights_):
        print(f"{name:<22}{raw:8.3f}{normalized:9.3f}")


if __name__ == "__main__":
    main()
