"""Trace + replay against OctoMap's graph2tree: same voxels, identical float32 log-odds bits."""

import itertools
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from octotune import cli
from octotune.errors import InputError
from octotune.mapping import (GRAPH2TREE_DEFAULTS, ReplayMismatch, build_map, run_graph2tree,
                              synthetic_scans, to_local_frames, verify_against_graph2tree)
from octotune.octomap_io import ScanNode, read_graph, read_ot, write_graph, write_ot
from octotune.replay import load_trace, naive_occupancy, replay, replay_unique, save_trace, trace

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "octomap"
SPHERICAL = DATA / "spherical_scan.graph"
needs_graph2tree = pytest.mark.skipif(shutil.which("graph2tree") is None, reason="graph2tree is not installed")
DEFAULTS = (0.7, 0.4, 0.1192, 0.971)  # p_hit, p_miss, p_min, p_max


def table2_settings():
    """Every (p_max, p_hit, p_miss, p_min) of Table 2 with p_max >= p_hit >= 0.5 > p_miss >= p_min."""
    high, low = [0.5, 0.62, 0.74, 0.86, 0.98], [0.02, 0.14, 0.26, 0.38]
    return [dict(p_max=a, p_hit=b, p_miss=c, p_min=d)
            for a, b, c, d in itertools.product(high, high, low, low) if a >= b >= 0.5 > c >= d]


@pytest.fixture(scope="module")
def cloud_set(tmp_path_factory):
    """14 stereo-like scans around two boxes (global points) and the same with rotated local poses."""
    work = tmp_path_factory.mktemp("clouds")
    scans = synthetic_scans(14, seed=11)
    write_graph(work / "global.graph", scans)
    write_graph(work / "local.graph", to_local_frames(scans, seed=12))
    return work, scans


def _replayed_ot_bytes(tr, path, p_hit, p_miss, p_min, p_max):
    values = replay(tr, p_hit, p_miss, p_min, p_max)[:, 0]
    write_ot(path, tr.resolution, tr.keys, values)
    return path.read_bytes()


# ------------------------------------------------------------------------------------- vs graph2tree

@needs_graph2tree
@pytest.mark.parametrize("global_coords,max_range", [(True, 4.0), (False, 4.0), (False, -1.0)])
def test_spherical_scan_is_bit_identical_to_graph2tree(tmp_path, global_coords, max_range):
    tr = trace(read_graph(SPHERICAL), 0.1, max_range, global_coords=global_coords)
    run_graph2tree(SPHERICAL, tmp_path / "ref.ot", max_range=max_range, global_coords=global_coords)
    # the whole .ot file: voxel set, float32 values, pruning and inner nodes
    assert _replayed_ot_bytes(tr, tmp_path / "mine.ot", *DEFAULTS) == (tmp_path / "ref.ot").read_bytes()


@needs_graph2tree
def test_synthetic_cloud_set_defaults_and_20_table2_settings(cloud_set, tmp_path):
    work, scans = cloud_set
    distances = np.concatenate([np.linalg.norm(s.points - s.translation, axis=1) for s in scans])
    assert (distances > 4.0).mean() > 0.1  # max-range truncation really happens
    tr = trace(scans, 0.1, 4.0)
    run_graph2tree(work / "global.graph", tmp_path / "ref.ot", max_range=4.0)
    assert _replayed_ot_bytes(tr, tmp_path / "mine.ot", *DEFAULTS) == (tmp_path / "ref.ot").read_bytes()
    rng = np.random.default_rng(2021)
    grid = table2_settings()
    picked = [grid[i] for i in rng.choice(len(grid), 20, replace=False)]
    picked.append(dict(p_max=0.98, p_hit=0.5, p_miss=0.38, p_min=0.02))  # zero hit update
    picked.append(dict(p_max=0.5, p_hit=0.5, p_miss=0.02, p_min=0.02))  # hits never raise a voxel above 0
    report = verify_against_graph2tree(work / "global.graph", tr, picked, tmp_path / "verify")
    assert report["identical"] and report["n_settings"] == 22 and report["n_voxels"] == tr.n_voxels


@needs_graph2tree
def test_rotated_translated_poses_without_g(cloud_set, tmp_path):
    work, _ = cloud_set
    local = read_graph(work / "local.graph")
    assert not np.allclose(local[0].rotation, [1, 0, 0, 0])
    tr = trace(local, 0.1, 4.0, global_coords=False)
    run_graph2tree(work / "local.graph", tmp_path / "ref.ot", max_range=4.0, global_coords=False)
    assert _replayed_ot_bytes(tr, tmp_path / "mine.ot", *DEFAULTS) == (tmp_path / "ref.ot").read_bytes()
    report = verify_against_graph2tree(work / "local.graph", tr, table2_settings()[::97], tmp_path / "verify")
    assert report["identical"]


@needs_graph2tree
def test_verify_raises_on_a_wrong_trace(cloud_set, tmp_path):
    work, scans = cloud_set
    wrong = trace(scans[:-1], 0.1, 4.0)  # one scan missing
    with pytest.raises(ReplayMismatch, match="global.graph"):
        verify_against_graph2tree(work / "global.graph", wrong, [GRAPH2TREE_DEFAULTS], tmp_path)


# --------------------------------------------------------------------------------------- hand cases

def _ray_scans(*clouds):
    """Scans from the centre of voxel (32768, 32768, 32768) at 0.1 m with points along +x."""
    origin = (0.05, 0.05, 0.05)
    return [ScanNode.from_global(origin, [(x, 0.05, 0.05) for x in xs]) for xs in clouds]


def test_hand_made_rays_sequences_and_naive_map():
    # scan 0: a point 5 voxels along +x; scan 1: a point 3 voxels along +x
    tr = trace(_ray_scans([0.55], [0.35]), 0.1, -1.0)
    x = tr.keys[:, 0].astype(int) - 32768
    assert x.tolist() == [0, 1, 2, 3, 4, 5] and np.all(tr.keys[:, 1:] == 32768)
    sequences = [tr.sequence(i).tolist() for i in tr.sequence_id]
    # voxels 0-2: missed twice; 3: missed, then hit; 4: missed once; 5: hit once
    assert sequences == [[0, 0], [0, 0], [0, 0], [0, 1], [0], [1]]
    assert naive_occupancy(tr).tolist() == [False, False, False, True, False, True]
    assert tr.n_sequences == 4  # [0], [0, 0], [0, 1], [1]
    hit, miss, lo, hi = (np.float32(np.log(p / (1 - p))) for p in DEFAULTS)
    values = replay(tr, *DEFAULTS)[:, 0]
    assert values[0] == np.float32(miss + miss) and values[3] == np.float32(miss + hit)
    assert values[4] == miss and values[5] == hit


def test_hit_wins_over_miss_within_a_scan_and_max_range_truncation():
    # one scan, two points: the nearer ray ends in voxel 3, the farther one passes through it
    tr = trace(_ray_scans([0.35, 0.55]), 0.1, -1.0)
    sequences = {int(k[0]) - 32768: tr.sequence(i).tolist() for k, i in zip(tr.keys, tr.sequence_id)}
    assert sequences == {0: [0], 1: [0], 2: [0], 3: [1], 4: [0], 5: [1]}
    # max range 0.3 m: the ray to 0.55 stops at 0.35 (voxel 3 not included, the end cell), no hit
    tr = trace(_ray_scans([0.55]), 0.1, 0.3)
    assert (tr.keys[:, 0].astype(int) - 32768).tolist() == [0, 1, 2]
    assert not naive_occupancy(tr).any()


def test_clamping_saturates_and_replay_matches_a_plain_loop(cloud_set):
    _, scans = cloud_set
    tr = trace(scans, 0.1, 4.0)
    grid = table2_settings()
    settings = {k: np.array([g[k] for g in grid]) for k in ("p_hit", "p_miss", "p_min", "p_max")}
    unique = replay_unique(tr, settings["p_hit"], settings["p_miss"], settings["p_min"], settings["p_max"])
    assert unique.shape == (tr.n_sequences, len(grid)) and unique.dtype == np.float32
    rng = np.random.default_rng(5)
    for u in rng.choice(tr.n_sequences, 40, replace=False):
        for s in rng.choice(len(grid), 12, replace=False):
            l_hit, l_miss, l_min, l_max = (np.float32(np.log(p / (1 - p))) for p in
                                           (grid[s]["p_hit"], grid[s]["p_miss"], grid[s]["p_min"], grid[s]["p_max"]))
            value = np.float32(0.0)
            for bit in tr.sequence(u):
                value = np.float32(value + (l_hit if bit else l_miss))
                value = min(max(value, l_min), l_max)
            assert unique[u, s].view(np.uint32) == np.float32(value).view(np.uint32)
    full = replay(tr, settings["p_hit"][:3], settings["p_miss"][:3], settings["p_min"][:3], settings["p_max"][:3])
    np.testing.assert_array_equal(full, unique[tr.sequence_id, :3])


def test_trace_structure(cloud_set):
    _, scans = cloud_set
    tr = trace(scans, 0.1, 4.0)
    order = np.lexsort((tr.keys[:, 2], tr.keys[:, 1], tr.keys[:, 0]))
    np.testing.assert_array_equal(order, np.arange(tr.n_voxels))
    assert len(np.unique(tr.keys, axis=0)) == tr.n_voxels
    lengths = tr.sequence_lengths
    assert lengths.min() >= 1 and lengths.max() <= tr.n_scans == len(scans)
    assert tr.n_sequences < tr.n_voxels / 5  # deduplication pays off
    unlimited = trace(scans, 0.1, -1.0)
    assert unlimited.n_voxels > tr.n_voxels  # truncation at 4 m removes far voxels
    assert naive_occupancy(unlimited).sum() > naive_occupancy(tr).sum()


def test_save_load_round_trip_is_deterministic(cloud_set, tmp_path):
    _, scans = cloud_set
    tr = trace(scans[:5], 0.1, 4.0)
    save_trace(tmp_path / "a.npz", tr)
    save_trace(tmp_path / "b.npz", trace(scans[:5], 0.1, 4.0))
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    back = load_trace(tmp_path / "a.npz")
    for name in ("keys", "sequence_id", "sequence_offsets", "sequence_bits"):
        np.testing.assert_array_equal(getattr(back, name), getattr(tr, name))
    assert (back.resolution, back.max_range, back.n_scans, back.global_coords) == (0.1, 4.0, 5, True)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="bad.npz"):
        load_trace(tmp_path / "bad.npz")


@pytest.mark.parametrize("p_hit,p_miss,p_min,p_max,message", [
    (1.2, 0.4, 0.1192, 0.971, "p_hit"),
    (0.7, 0.0, 0.1192, 0.971, "p_miss"),
    (0.7, np.nan, 0.1192, 0.971, "p_miss"),
    (0.4, 0.7, 0.1192, 0.971, "p_miss .* below p_hit"),
    (0.7, 0.4, 0.971, 0.1192, "p_min .* below p_max"),
])
def test_bad_probabilities_are_input_errors(p_hit, p_miss, p_min, p_max, message):
    tr = trace(_ray_scans([0.55]), 0.1, -1.0)
    with pytest.raises(InputError, match=message):
        replay(tr, p_hit, p_miss, p_min, p_max)


def test_build_map_uses_the_given_sensor_model():
    scans = _ray_scans([0.55], [0.55])
    voxels = build_map(scans, p_hit=0.86, p_miss=0.26, p_min=0.14, p_max=0.98)
    hit = np.float32(np.log(0.86 / 0.14))
    assert voxels.log_odds[-1] == np.float32(hit + hit)


# ---------------------------------------------------------------------------------------------- CLI

@needs_graph2tree
def test_cli_replay_equals_cli_graph2tree(cloud_set, tmp_path):
    work, _ = cloud_set
    args = ["-i", str(work / "local.graph"), "-res", "0.1", "-m", "4", "-sensor", "0.26", "0.86",
            "-clamping", "0.14", "0.98"]
    assert cli.main(["map", *args, "-o", str(tmp_path / "replay.ot")]) == 0
    assert cli.main(["map", *args, "-o", str(tmp_path / "g2t.ot"), "--engine", "cli"]) == 0
    assert (tmp_path / "replay.ot").read_bytes() == (tmp_path / "g2t.ot").read_bytes()
    args = ["-i", str(work / "global.graph"), "-m", "4", "-g"]
    assert cli.main(["map", *args, "-o", str(tmp_path / "replay.bt")]) == 0
    assert cli.main(["map", *args, "-o", str(tmp_path / "g2t.bt"), "--engine", "cli"]) == 0
    assert (tmp_path / "replay.bt").read_bytes() == (tmp_path / "g2t.bt").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g2t.bt", "g2t.ot", "replay.bt", "replay.ot"]


@pytest.mark.parametrize("engine", ["replay", "cli"])
def test_cli_bad_input_exits_nonzero_without_output(tmp_path, capsys, engine):
    if engine == "cli" and shutil.which("graph2tree") is None:
        pytest.skip("graph2tree is not installed")
    raw = SPHERICAL.read_bytes()
    (tmp_path / "cut.graph").write_bytes(raw[: len(raw) // 2])
    out = tmp_path / "out" / "map.ot"
    cases = [
        ["-i", str(tmp_path / "cut.graph")],
        ["-i", str(tmp_path / "missing.graph")],
        ["-i", str(SPHERICAL), "-sensor", "0.7", "0.4"],
        ["-i", str(SPHERICAL), "-clamping", "0.5", "1.5"],
    ]
    for args in cases:
        assert cli.main(["map", *args, "-o", str(out), "--engine", engine]) == 2
        assert "error" in capsys.readouterr().err
        assert not out.exists()
        assert not out.parent.exists() or list(out.parent.iterdir()) == []


def test_cli_help_lists_graph2tree_options():
    result = subprocess.run([sys.executable, "-m", "octotune", "map", "--help"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parents[1])
    for option in ("-res", "-m", "-sensor", "-clamping", "-g", "--engine"):
        assert option in result.stdout
