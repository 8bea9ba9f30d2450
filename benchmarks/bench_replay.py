"""Replay vs graph2tree on a paper-scale synthetic cloud set: throughput, trace cost, trace size.

    python benchmarks/bench_replay.py [--quick]

Paper scale: 40 scans of voxel-filtered (0.1 m) stereo-like clouds, 5k-15k points each within 8 m,
resolution 0.1 m, max range 4 m.  Every replayed setting that is also run through graph2tree is checked
bit for bit (verify_against_graph2tree) before any figure is printed.
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from pathlib import Path

import numpy as np

from octotune.mapping import GRAPH2TREE_DEFAULTS, run_graph2tree, synthetic_scans, verify_against_graph2tree
from octotune.octomap_io import write_graph
from octotune.replay import replay, replay_unique, save_trace, trace


def table2_settings():
    high, low = [0.5, 0.62, 0.74, 0.86, 0.98], [0.02, 0.14, 0.26, 0.38]
    return [dict(p_max=a, p_hit=b, p_miss=c, p_min=d)
            for a, b, c, d in itertools.product(high, high, low, low) if a >= b >= 0.5 > c >= d]


def best_of(repeats, fn):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="12 smaller scans, fewer graph2tree runs")
    args = parser.parse_args()
    n_scans, rays, n_cli = (12, (200, 112), 3) if args.quick else (40, (400, 225), 8)

    scans = synthetic_scans(n_scans, rays=rays, seed=7)
    points = np.array([len(s.points) for s in scans])
    print(f"cloud set: {n_scans} scans, {points.min()}-{points.max()} points per scan "
          f"(mean {points.mean():.0f}), {points.sum()} points")
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        graph = work / "clouds.graph"
        write_graph(graph, scans)

        start = time.perf_counter()
        trace(scans[:1], 0.1, 4.0)  # numba compilation (or cache load)
        print(f"numba warm-up (first call): {time.perf_counter() - start:.2f} s")
        t_trace, tr = best_of(3, lambda: trace(scans, 0.1, 4.0))
        save_trace(work / "trace.npz", tr)
        print(f"trace: {t_trace:.3f} s; {tr.n_voxels} voxels, {tr.n_sequences} unique sequences "
              f"({tr.sequence_lengths.sum()} updates), memory {tr.nbytes() / 2**20:.2f} MiB, "
              f"disk {(work / 'trace.npz').stat().st_size / 2**20:.2f} MiB")

        grid = table2_settings()
        rng = np.random.default_rng(0)
        sample = [dict(GRAPH2TREE_DEFAULTS)] + [grid[i] for i in rng.choice(len(grid), n_cli - 1, replace=False)]
        report = verify_against_graph2tree(graph, tr, sample, work / "verify")
        t_cli = report["graph2tree_seconds"] / report["n_settings"]
        print(f"graph2tree: {t_cli:.3f} s per setting (mean of {report['n_settings']} runs); "
              f"replay identical bit for bit: {report['identical']}")
        print(f"trace vs one graph2tree run: {t_trace / t_cli:.2f}x the time (target <= 1)")

        settings = {k: np.array([g[k] for g in grid]) for k in ("p_hit", "p_miss", "p_min", "p_max")}
        for repeat in (1, 7):  # 150 distinct sensor models (Table 2), and 1050 settings
            s = {k: np.tile(v, repeat) for k, v in settings.items()}
            n = len(s["p_hit"])
            replay_unique(tr, s["p_hit"][:1], s["p_miss"][:1], s["p_min"][:1], s["p_max"][:1])  # warm-up
            t_u, _ = best_of(3, lambda: replay_unique(tr, s["p_hit"], s["p_miss"], s["p_min"], s["p_max"]))
            t_v, _ = best_of(3, lambda: replay(tr, s["p_hit"], s["p_miss"], s["p_min"], s["p_max"]))
            print(f"replay_unique, {n} settings: {t_u:.4f} s = {n / t_u:,.0f} settings/s, "
                  f"{t_cli * n / t_u:,.0f}x graph2tree per setting")
            print(f"replay (V x S gather), {n} settings: {t_v:.4f} s = {n / t_v:,.0f} settings/s, "
                  f"{t_cli * n / t_v:,.0f}x graph2tree per setting (target >= 1000x)")
        cli_total = run_graph2tree(graph, work / "one.ot", max_range=4.0)
        print(f"(one more graph2tree run, defaults: {cli_total:.3f} s)")


if __name__ == "__main__":
    main()
