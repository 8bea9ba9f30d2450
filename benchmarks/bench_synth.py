"""Benchmark of the synthetic data set renderer (octotune.synth).

Prints: compile/first-call time; wall and CPU time of one 1280x720 stereo pair per environment and
texture (supersample 2 and 1); the sensor model and PNG encoding time and size; and, as a sanity check
that textures matter, StereoSGBM's disparity quality on box, ground, environment and sky pixels.

    .venv/bin/python benchmarks/bench_synth.py [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from octotune import synth


def timed(fn, repeat=3):
    best_wall, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        best_wall, best_cpu = min(best_wall, time.perf_counter() - w), min(best_cpu, time.process_time() - c)
    return best_wall, best_cpu, out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="one repetition, fewer cases")
    args = parser.parse_args()
    repeat = 1 if args.quick else 3
    camera = synth.zed_camera(1280, 720)
    T_sc = synth.camera_path(120, seed=2)[0]

    w = time.perf_counter()
    synth.render_pair(synth.make_scene("parking", "voronoi", "T", 2), synth.zed_camera(64, 36), T_sc,
                      with_geometry=True)
    print(f"first call (numba compile, or load from cache): {time.perf_counter() - w:.1f} s")

    print("\n1280x720 stereo pair (two views + sensor model), best of", repeat)
    for env in synth.ENVIRONMENTS:
        for tex in synth.TEXTURES:
            scene = synth.make_scene(env, tex, "T", 2)
            for ss in (2, 1):
                wall, cpu, _ = timed(lambda: synth.render_pair(scene, camera, T_sc, supersample=ss), repeat)
                print(f"  {env:8s} {tex:7s} supersample {ss}: wall {wall:.2f} s, cpu {cpu:.2f} s")

    scene = synth.make_scene("building", "voronoi", "T", 2)
    rgb = synth.render_linear(scene, camera, T_sc)
    wall, _, bgr = timed(lambda: synth.expose(rgb, camera, False, np.random.default_rng(0)), repeat)
    print(f"\nsensor model (one view): {wall * 1000:.0f} ms")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "x.png"
        wall, _, _ = timed(lambda: cv2.imwrite(str(path), bgr, [cv2.IMWRITE_PNG_COMPRESSION, 3]), repeat)
        print(f"PNG encode (one view): {wall * 1000:.0f} ms, {path.stat().st_size / 1e6:.2f} MB")

        frames = 6
        w = time.perf_counter()
        synth.render_dataset(Path(tmp) / "ds", "parking", "plain", "S", 1, frames=frames, keyframes=2)
        per = (time.perf_counter() - w) / frames
        size = sum(p.stat().st_size for p in (Path(tmp) / "ds").rglob("*")) / frames
        print(f"render_dataset at 1280x720: {per:.2f} s per frame pair incl. PNG, {size / 1e6:.1f} MB per pair"
              f" -> 120 frames: {120 * per:.0f} s, {120 * size / 1e9:.2f} GB")

    print("\nStereoSGBM (block 7, 128 disparities, uniqueness 10, MODE_HH) on 1280x720: fraction of pixels "
          "with |d - d_true| < 1 px")
    for env in synth.ENVIRONMENTS:
        for tex in synth.TEXTURES:
            scene = synth.make_scene(env, tex, "T", 2)
            left, right, depth, ids = synth.render_pair(scene, camera, T_sc, with_geometry=True)
            bs = 7
            sgbm = cv2.StereoSGBM_create(0, 128, bs, 8 * bs * bs, 32 * bs * bs, 1, 63, 10, 0, 0,
                                         cv2.STEREO_SGBM_MODE_HH)
            d = sgbm.compute(cv2.cvtColor(left, cv2.COLOR_BGR2GRAY),
                             cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)).astype(float) / 16
            true = camera.fx * camera.baseline / depth
            parts = {"box": (ids >= synth.BOX_ID) & (ids < synth.FACADE_ID), "ground": ids == synth.GROUND_ID,
                     "env": ids >= synth.FACADE_ID, "sky": ids == synth.SKY_ID}
            cells = []
            for name, mask in parts.items():
                if mask.any():
                    good = (d > 0) & mask & (np.abs(d - true) < 1)
                    cells.append(f"{name} {good.sum() / mask.sum():.2f}")
            print(f"  {env:8s} {tex:7s}: " + ", ".join(cells))


if __name__ == "__main__":
    main()
