"""The mapping stage: OctoMap maps of scan graphs, by exact replay or by OctoMap's own ``graph2tree``.

``octotune map`` takes graph2tree's options (``-i -o -res -m -sensor PMISS PHIT -clamping PMIN PMAX
-g``) and writes the map graph2tree would write as ``<out>.ot`` (the full, pruned OcTree); an output
name ending in ``.bt`` gets the maximum-likelihood binary tree instead.  ``--engine replay`` (default)
traces and replays in Python, bit-identical to ``--engine cli``, which runs ``/usr/bin/graph2tree``.
Defaults are graph2tree's: resolution 0.1 m, unlimited range, p_hit 0.7, p_miss 0.4, clamping
0.1192 / 0.971.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from .errors import InputError
from .fileio import atomic_path
from .octomap_io import OcTreeVoxels, ScanNode, read_graph, read_ot, write_bt, write_ot
from .replay import replay, sensor_model_log_odds, trace as trace_scans

#: OctoMap's default sensor model (``AbstractOccupancyOcTree``), as graph2tree uses it.
GRAPH2TREE_DEFAULTS = {"p_hit": 0.7, "p_miss": 0.4, "p_min": 0.1192, "p_max": 0.971}


class ReplayMismatch(RuntimeError):
    """Replay and graph2tree disagree: the replay engine is not exact for this input."""


def _graph2tree_executable():
    exe = shutil.which("graph2tree")
    if exe is None:
        raise InputError("graph2tree not found on PATH: install OctoMap's tools (Debian: apt-get install "
                         "octomap-tools) or use the replay engine")
    return exe


def _sensor_model(p_hit, p_miss, p_min, p_max):
    """Fill graph2tree's defaults and validate; returns the four probabilities as floats."""
    model = {k: float(GRAPH2TREE_DEFAULTS[k] if v is None else v)
             for k, v in (("p_hit", p_hit), ("p_miss", p_miss), ("p_min", p_min), ("p_max", p_max))}
    sensor_model_log_odds(model["p_hit"], model["p_miss"], model["p_min"], model["p_max"])
    return model


def run_graph2tree(graph_path, out_ot_path, *, resolution=0.1, max_range=-1.0, p_miss=None, p_hit=None,
                   p_min=None, p_max=None, global_coords=True, log=None, bt_path=None):
    """Run OctoMap's ``graph2tree`` on ``graph_path`` and move its full ``.ot`` to ``out_ot_path``.

    graph2tree ``-o X`` writes ``X`` (.bt), ``X.ot`` and ``X_ml.ot``; it runs in a temporary directory
    beside the output, and the results are renamed into place only when it succeeded (its .bt goes to
    ``bt_path`` if given).  Probabilities left None keep graph2tree's defaults; ``log`` (a path)
    receives graph2tree's output.  Returns the wall time in seconds.
    """
    graph_path, out_ot_path = Path(graph_path), Path(out_ot_path)
    exe = _graph2tree_executable()
    read_graph(graph_path)  # graph2tree silently accepts truncated graphs; fail clearly instead
    if not resolution > 0:
        raise InputError(f"resolution must be positive, got {resolution}")
    cmd = [exe, "-i", str(graph_path.resolve()), "-o", "map.bt", "-res", repr(float(resolution)),
           "-m", repr(float(max_range))]
    if p_miss is not None or p_hit is not None:
        model = _sensor_model(p_hit, p_miss, p_min, p_max)
        cmd += ["-sensor", repr(model["p_miss"]), repr(model["p_hit"])]
    if p_min is not None or p_max is not None:
        model = _sensor_model(p_hit, p_miss, p_min, p_max)
        cmd += ["-clamping", repr(model["p_min"]), repr(model["p_max"])]
    if global_coords:
        cmd.append("-g")
    out_ot_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{out_ot_path.name}.", dir=out_ot_path.parent) as work:
        start = time.perf_counter()
        result = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
        seconds = time.perf_counter() - start
        if log is not None:
            with open(log, "a") as handle:
                handle.write(f"$ {' '.join(cmd)}\n{result.stdout}{result.stderr}")
        produced = Path(work) / "map.bt.ot"
        if result.returncode != 0 or not produced.exists():
            raise InputError(f"{graph_path}: graph2tree failed (exit {result.returncode}): "
                             f"{(result.stderr or result.stdout).strip()[-500:]}")
        moves = [(produced, out_ot_path)] + ([(Path(work) / "map.bt", Path(bt_path))] if bt_path else [])
        for source, target in moves:
            with atomic_path(target) as tmp:  # a rename, or a copy if the target is on another file system
                shutil.move(source, tmp)
    return seconds


def build_map(scans, *, resolution=0.1, max_range=-1.0, p_hit=0.7, p_miss=0.4, p_min=0.1192, p_max=0.971,
              global_coords=True) -> OcTreeVoxels:
    """The map graph2tree builds from ``scans`` (list of ScanNode), via trace + replay."""
    model = _sensor_model(p_hit, p_miss, p_min, p_max)
    traced = trace_scans(scans, resolution, max_range, global_coords=global_coords)
    values = replay(traced, model["p_hit"], model["p_miss"], model["p_min"], model["p_max"])[:, 0]
    return OcTreeVoxels(traced.resolution, traced.keys, values)


def verify_against_graph2tree(graph_path, trace, settings, workdir) -> dict:
    """Check replay against graph2tree for each setting: same voxel set, identical float32 bits.

    Parameters
    ----------
    graph_path : path of the scan graph ``trace`` was made from (with ``trace.global_coords``)
    trace : :class:`~octotune.replay.Trace`
    settings : iterable of mappings with keys p_hit, p_miss, p_min, p_max (e.g. DataFrame records)
    workdir : directory for graph2tree's output (created; files are removed after each comparison)

    Returns a summary dict (settings checked, voxels compared, timings); raises :class:`ReplayMismatch`
    naming the first setting and voxel that differ.
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    settings = [dict(s) for s in settings]
    if not settings:
        raise InputError("verify_against_graph2tree: no settings given")
    columns = {k: np.array([float(s[k]) for s in settings]) for k in ("p_hit", "p_miss", "p_min", "p_max")}
    start = time.perf_counter()
    replayed = replay(trace, columns["p_hit"], columns["p_miss"], columns["p_min"], columns["p_max"])
    replay_seconds = time.perf_counter() - start
    cli_seconds = 0.0
    out = workdir / "verify.ot"
    for index, setting in enumerate(settings):
        cli_seconds += run_graph2tree(graph_path, out, resolution=trace.resolution, max_range=trace.max_range,
                                      p_hit=setting["p_hit"], p_miss=setting["p_miss"],
                                      p_min=setting["p_min"], p_max=setting["p_max"],
                                      global_coords=trace.global_coords)
        reference = read_ot(out)
        out.unlink()
        name = ", ".join(f"{k}={setting[k]!r}" for k in ("p_hit", "p_miss", "p_min", "p_max"))
        if not np.array_equal(reference.keys, trace.keys):
            raise ReplayMismatch(f"{graph_path}: setting {name}: graph2tree has {len(reference)} voxels, "
                                 f"replay {trace.n_voxels}, or other keys")
        ours = replayed[:, index].view(np.uint32)
        theirs = reference.log_odds.view(np.uint32)
        if not np.array_equal(ours, theirs):
            bad = int(np.flatnonzero(ours != theirs)[0])
            raise ReplayMismatch(f"{graph_path}: setting {name}: voxel key {trace.keys[bad].tolist()} has "
                                 f"log-odds {reference.log_odds[bad]!r} in graph2tree, "
                                 f"{replayed[bad, index]!r} in replay")
    return {"graph": str(graph_path), "n_settings": len(settings), "n_voxels": trace.n_voxels,
            "identical": True, "graph2tree_seconds": cli_seconds, "replay_seconds": replay_seconds}


# ----------------------------------------------------------------------------------------------------
# Synthetic scans (tests and benchmarks)
# ----------------------------------------------------------------------------------------------------

def synthetic_scans(n_scans=12, *, rays=(96, 54), boxes=None, radius=3.0, max_depth=8.0, voxel=0.1,
                    outliers=0.02, seed=0):
    """Stereo-like cloud set: cameras on a circle looking at boxes on a ground plane.

    World frame as the project's (x right, y down, z forward, metres); the ground is y = 1.  Camera i
    sits on a circle of ``radius`` around the origin at 1 m height, looks at the scene centre, and
    casts a ``rays`` = (width, height) pinhole grid (90 x 60 degrees field of view).  Points carry
    depth-proportional noise plus a fraction of ``outliers`` along the rays, are cut at ``max_depth``
    along the optical axis and voxel-filtered to centroids at ``voxel`` metres (as PCL's VoxelGrid).
    Returns a list of ScanNode with global points (float32) and the camera centre as origin.
    """
    rng = np.random.default_rng(seed)
    if boxes is None:  # (centre, size): two boxes on the ground near the centre
        boxes = [((0.0, 0.8, 0.0), (0.8, 0.4, 0.4)), ((-0.6, 0.7, 0.5), (0.4, 0.6, 0.4))]
    lo = np.array([np.subtract(c, np.divide(s, 2)) for c, s in boxes])
    hi = np.array([np.add(c, np.divide(s, 2)) for c, s in boxes])
    width, height = rays
    u = np.tan(np.radians(45.0)) * np.linspace(-1, 1, width)
    v = np.tan(np.radians(30.0)) * np.linspace(-1, 1, height)
    uu, vv = np.meshgrid(u, v)
    local = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)], axis=1)  # camera frame, z forward
    scans = []
    for i in range(n_scans):
        angle = 2 * np.pi * i / n_scans + rng.uniform(-0.1, 0.1)
        centre = np.array([radius * np.sin(angle), rng.uniform(-0.05, 0.05), -radius * np.cos(angle)])
        forward = np.array([0.0, 0.5, 0.0]) - centre
        forward /= np.linalg.norm(forward)
        right = np.cross([0.0, 1.0, 0.0], forward)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        rotation = np.stack([right, down, forward], axis=1)  # world_from_camera
        dirs = local @ rotation.T
        t = np.full(len(dirs), np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_ground = (1.0 - centre[1]) / dirs[:, 1]
            t = np.where(t_ground > 0, t_ground, t)
            for b_lo, b_hi in zip(lo, hi):  # slab test
                t0 = (b_lo - centre) / dirs
                t1 = (b_hi - centre) / dirs
                t_near = np.max(np.minimum(t0, t1), axis=1)
                t_far = np.min(np.maximum(t0, t1), axis=1)
                inside = (t_near <= t_far) & (t_near > 0)
                t = np.where(inside & (t_near < t), t_near, t)
        depth = t  # local z component is 1, so t is the depth along the optical axis
        keep = np.isfinite(depth) & (depth <= max_depth)
        depth, ray_dirs = depth[keep], dirs[keep]
        depth = depth + rng.normal(0.0, 0.005 * depth**2)
        wild = rng.random(len(depth)) < outliers
        depth[wild] = rng.uniform(0.5, max_depth, wild.sum())
        points = centre + ray_dirs * depth[:, None]
        cells = np.floor(points / voxel).astype(np.int64) + (1 << 20)  # non-negative, 21 bits each
        cell_code = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
        _, inverse, counts = np.unique(cell_code, return_inverse=True, return_counts=True)
        centroids = np.stack([np.bincount(inverse, weights=points[:, k]) for k in range(3)], axis=1)
        scans.append(ScanNode.from_global(centre, (centroids / counts[:, None]).astype(np.float32), id=i))
    return scans


def to_local_frames(scans, seed=0):
    """The same clouds as scan-frame points with random rotated poses (for ``graph2tree`` without ``-g``).

    Each scan gets a random unit quaternion (w, x, y, z) and its origin as translation; the points
    become ``R^T (p - t)`` in float64, rounded to float32.
    """
    rng = np.random.default_rng(seed)
    out = []
    for scan in scans:
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        local = (scan.points.astype(np.float64) - scan.translation) @ rot
        out.append(ScanNode(scan.translation, q, local.astype(np.float32), scan.id))
    return out


# ----------------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------------

def add_arguments(parser):
    parser.add_argument("-i", dest="input", required=True, metavar="SCANS.graph", help="input scan graph")
    parser.add_argument("-o", dest="output", required=True, metavar="OUT.ot",
                        help="output map: .ot (full OcTree, as graph2tree's <out>.ot) or .bt (max. likelihood)")
    parser.add_argument("-res", dest="resolution", type=float, default=0.1, metavar="R",
                        help="resolution in metres (default 0.1)")
    parser.add_argument("-m", dest="max_range", type=float, default=-1.0, metavar="MAXRANGE",
                        help="max range in metres; longer rays are truncated and give no hit (default -1: none)")
    parser.add_argument("-sensor", nargs=2, type=float, metavar=("PMISS", "PHIT"),
                        help="sensor model miss and hit probabilities (default 0.4 0.7)")
    parser.add_argument("-clamping", nargs=2, type=float, metavar=("PMIN", "PMAX"),
                        help="clamping probabilities (default 0.1192 0.971)")
    parser.add_argument("-g", dest="global_coords", action="store_true",
                        help="points are already global; the pose translation is the sensor origin")
    parser.add_argument("--engine", choices=("replay", "cli"), default="replay",
                        help="replay (exact, in Python) or cli (OctoMap's graph2tree); default replay")


def run(args) -> int:
    p_miss, p_hit = args.sensor if args.sensor else (None, None)
    p_min, p_max = args.clamping if args.clamping else (None, None)
    model = _sensor_model(p_hit, p_miss, p_min, p_max)
    if not args.resolution > 0:
        raise InputError(f"-res must be positive, got {args.resolution}")
    output = Path(args.output)
    if args.engine == "cli":
        if output.suffix == ".bt":
            with atomic_path(output) as tmp_bt, tempfile.TemporaryDirectory(dir=output.parent) as work:
                run_graph2tree(args.input, Path(work) / "map.ot", resolution=args.resolution,
                               max_range=args.max_range, p_miss=p_miss, p_hit=p_hit, p_min=p_min,
                               p_max=p_max, global_coords=args.global_coords, bt_path=tmp_bt)
        else:
            run_graph2tree(args.input, output, resolution=args.resolution, max_range=args.max_range,
                           p_miss=p_miss, p_hit=p_hit, p_min=p_min, p_max=p_max,
                           global_coords=args.global_coords)
        return 0
    scans = read_graph(args.input)
    voxels = build_map(scans, resolution=args.resolution, max_range=args.max_range,
                       global_coords=args.global_coords, **model)
    if output.suffix == ".bt":
        # graph2tree's .bt: maximum likelihood at the default threshold 0.5 (log-odds 0)
        write_bt(output, voxels.resolution, voxels.keys, voxels.occupied(0.5))
    else:
        write_ot(output, voxels.resolution, voxels.keys, voxels.log_odds)
    return 0
