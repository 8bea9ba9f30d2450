"""Node classification (paper section 4.5; DESIGN.md "Classification") and ``octotune eval``."""

import importlib.util
import itertools
import json
import shutil
import subprocess

import numpy as np
import pytest

from octotune.classify import NEIGHBOUR_OFFSETS, Classifier, classify_map, rates
from octotune.cli import main
from octotune.dataset import ZED_HD720, Box, Camera, DatasetInfo, Ground, dump_dataset
from octotune.errors import InputError
from octotune.groundtruth import OCCUPIED, UNKNOWN, ground_truth_labels
from octotune.logodds import logodds

RES = 0.1
K0 = 32768


def scene(boxes, ground_y=10.0):
    return DatasetInfo("test", "", "", "", Camera(**ZED_HD720), Ground(np.array([0.0, -1.0, 0.0]), ground_y),
                       tuple(boxes))


def dot_box(*voxel):
    """A 2 cm box in the middle of one voxel: that voxel is the only ground-truth-occupied one."""
    return Box((np.array(voxel, float) + 0.5) * RES, np.full(3, 0.02), np.eye(3))


def keys_of(indices):
    return np.asarray(indices, dtype=np.int64).reshape(-1, 3) + K0


def reference_counts(keys, log_odds, info, resolution, p_t):
    """[TP, FP, TN, FN] straight from the definition, with dicts and sets."""
    threshold = logodds(p_t)
    offsets = sorted(itertools.product((-1, 0, 1), repeat=3), key=lambda d: (sum(map(abs, d)), d))
    state = {tuple(int(v) for v in k): bool(np.float32(l) >= threshold) for k, l in zip(keys, log_odds)}
    region = sorted({tuple(k + o for k, o in zip(key, d)) for key in state for d in offsets})
    truth = dict(zip(region, ground_truth_labels(np.array(region), info, resolution).tolist()))
    associated = set()
    tp = fp = tn = fn = 0
    for key in sorted(state):
        if truth[key] == UNKNOWN:
            continue
        if not state[key]:
            tn, fn = (tn, fn + 1) if truth[key] == OCCUPIED else (tn + 1, fn)
            continue
        for d in offsets:
            other = tuple(k + o for k, o in zip(key, d))
            if truth[other] == OCCUPIED and other not in associated:
                associated.add(other)
                tp += 1
                break
        else:
            fp += 1
    return [tp, fp, tn, fn]


def test_neighbour_order():
    assert NEIGHBOUR_OFFSETS.shape == (27, 3)
    assert NEIGHBOUR_OFFSETS[0].tolist() == [0, 0, 0]
    assert NEIGHBOUR_OFFSETS[1:7].tolist() == [[-1, 0, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1], [0, 1, 0], [1, 0, 0]]
    assert NEIGHBOUR_OFFSETS[-1].tolist() == [1, 1, 1]
    assert len({tuple(d) for d in NEIGHBOUR_OFFSETS}) == 27


def test_earlier_voxel_takes_the_ground_truth_voxel():
    # GT occupied: only (0,0,0).  Map (-1,0,0) comes first in key order and takes it; (0,0,0) itself,
    # visited later, finds it taken and no other GT voxel: FP.  (5,0,0) far away: FP.  (0,3,0) free: TN.
    info = scene([dot_box(0, 0, 0)])
    keys = keys_of([(0, 0, 0), (-1, 0, 0), (5, 0, 0), (0, 3, 0)])
    result = classify_map(keys, np.array([1.0, 1.0, 1.0, -1.0], np.float32), info, RES, 0.5)
    assert (result["TP"], result["FP"], result["TN"], result["FN"]) == (1, 2, 1, 0)
    assert result["TPR"] == 1.0 and result["FDR"] == pytest.approx(2 / 3)


def test_neighbour_order_ties_and_levels():
    # GT occupied: (5,5,4) and (5,5,6).  Map voxel (5,5,5) sees both at |d| = 1 and takes (0,0,-1)
    # first, i.e. (5,5,4).  (6,5,3) (later in key order) only neighbours (5,5,4): FP.  (6,5,7) only
    # neighbours (5,5,6): TP.
    info = scene([dot_box(5, 5, 4), dot_box(5, 5, 6)])
    counts = Classifier(keys_of([(6, 5, 3), (5, 5, 5), (6, 5, 7)]), info, RES).counts(np.ones(3, bool))
    assert counts.tolist() == [2, 1, 0, 0]
    # |d| = 1 before |d| = 2, although (-1,-1,0) < (0,0,1) as tuples: GT (1,1,1) and (2,2,2); map
    # (2,2,1) takes (2,2,2), so (3,3,3), which only neighbours (2,2,2), is FP.
    info = scene([dot_box(1, 1, 1), dot_box(2, 2, 2)])
    counts = Classifier(keys_of([(2, 2, 1), (3, 3, 3)]), info, RES).counts(np.ones(2, bool))
    assert counts.tolist() == [1, 1, 0, 0]
    # Own voxel first, although (-1,-1,-1) < (0,0,0) as tuples: map (2,2,2) takes itself, not (1,1,1).
    counts = Classifier(keys_of([(2, 2, 2), (3, 3, 3)]), info, RES).counts(np.ones(2, bool))
    assert counts.tolist() == [1, 1, 0, 0]


def test_unknown_voxels_are_skipped():
    # Ground at y = 1.0 m: voxel layer j = 10 is unknown.  GT voxel (0,9,0).  Map (0,10,0) is occupied
    # and first in key order, but skipped, so it neither counts nor takes (0,9,0) from (1,9,0).
    info = scene([dot_box(0, 9, 0)], ground_y=1.0)
    keys = keys_of([(0, 10, 0), (1, 9, 0), (1, 10, 0)])
    counts = Classifier(keys, info, RES).counts(np.array([True, True, False]))
    assert counts.tolist() == [1, 0, 0, 0]
    # Inside a box is unknown too (a 4-voxel cube [0,4]^3 raised off the ground; (1,1,1) is interior).
    big = Box(np.array([0.2, 0.2, 0.2]), np.full(3, 0.4), np.eye(3))
    clf = Classifier(keys_of([(1, 1, 1), (2, 2, 2), (0, 0, 0)]), scene([big]), RES)
    assert clf.labels_.tolist() == [UNKNOWN, UNKNOWN, OCCUPIED]
    assert clf.counts(np.array([True, True, False])).tolist() == [0, 0, 0, 1]


def test_threshold_equality_in_float32_counts_as_occupied():
    # Pick a p_t whose float32 log-odds is below the float64 one, so that a float64 comparison would
    # call the voxel free.
    p_t = next(p for p in np.linspace(0.51, 0.99, 49) if float(logodds(p)) < np.log(p / (1 - p)))
    level = logodds(p_t)
    info = scene([dot_box(0, 0, 0), dot_box(4, 0, 0)])
    keys = keys_of([(0, 0, 0), (4, 0, 0)])
    values = np.array([level, np.nextafter(level, np.float32(-np.inf))], np.float32)
    assert Classifier(keys, info, RES).counts_from_log_odds(values, p_t).tolist() == [1, 0, 0, 1]


def test_free_voxels_are_tn_or_fn_without_neighbourhood():
    info = scene([dot_box(0, 0, 0)])
    counts = Classifier(keys_of([(0, 0, 0), (1, 0, 0)]), info, RES).counts(np.zeros(2, bool))
    assert counts.tolist() == [0, 0, 1, 1]


def test_rates_nan_on_zero_denominator():
    tpr, fdr = rates(np.array([[3, 1, 5, 1], [0, 0, 4, 0], [0, 2, 0, 0]]))
    assert tpr[0] == 0.75 and fdr[0] == 0.25
    assert np.isnan(tpr[1]) and np.isnan(fdr[1])
    assert np.isnan(tpr[2]) and fdr[2] == 1.0


def random_scene_and_map(seed):
    rng = np.random.default_rng(seed)
    c, s = np.cos(0.7), np.sin(0.7)
    boxes = [Box(np.array([0.21, 0.64, 0.33]), np.array([0.4, 0.4, 0.3]), np.eye(3)),
             Box(np.array([0.55, 0.52, 0.1]), np.array([0.3, 0.6, 0.25]),
                 np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]))]
    info = scene(boxes, ground_y=0.85)
    grid = np.stack(np.meshgrid(np.arange(-3, 11), np.arange(0, 11), np.arange(-4, 8), indexing="ij"), -1).reshape(-1, 3)
    keys = keys_of(grid[rng.random(len(grid)) < 0.6])
    keys = keys[rng.permutation(len(keys))] if seed % 2 else keys    # unsorted input is allowed
    log_odds = rng.normal(0.0, 1.5, size=(len(keys), 6)).astype(np.float32)
    return info, keys, log_odds


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_equals_reference_on_random_maps(seed):
    info, keys, log_odds = random_scene_and_map(seed)
    clf = Classifier(keys, info, RES)
    thresholds = np.array([0.2, 0.35, 0.5, 0.62, 0.8, 0.95])
    batch = clf.counts_from_log_odds(log_odds, thresholds)
    assert batch.shape == (6, 4) and batch.dtype == np.int64
    for s, p_t in enumerate(thresholds):
        expected = reference_counts(keys, log_odds[:, s], info, RES, p_t)
        assert batch[s].tolist() == expected
        assert clf.counts_from_log_odds(log_odds[:, s], p_t).tolist() == expected
        assert clf.counts(log_odds[:, s] >= logodds(p_t)).tolist() == expected
    # Enough happens for the check to mean something: neighbours are associated (more TPs than map
    # voxels that are themselves GT-occupied), and there are FPs and FNs.
    assert batch[0, 0] > np.sum(clf.labels_ == OCCUPIED)
    assert batch[:, 1].min() > 0 and batch[:, 3].min() > 0


def test_one_map_many_thresholds_and_csr():
    info, keys, log_odds = random_scene_and_map(3)
    clf = Classifier(keys, info, RES)
    thresholds = np.linspace(0.1, 0.9, 9)
    many = clf.counts_from_log_odds(log_odds[:, 0], thresholds)
    assert many.tolist() == [clf.counts_from_log_odds(log_odds[:, 0], p).tolist() for p in thresholds]
    # Each map column at its own several thresholds (S, T) -> (S, T, 4), as the separate calls.
    grid = np.stack([thresholds[:4], thresholds[5:]])[[0, 1, 0, 1, 0, 1]]               # (6, 4)
    per_column = clf.counts_from_log_odds(log_odds, grid)
    assert per_column.shape == (6, 4, 4)
    for s in range(6):
        assert per_column[s].tolist() == clf.counts_from_log_odds(log_odds[:, s], grid[s]).tolist()
    with pytest.raises(InputError, match="do not match"):
        clf.counts_from_log_odds(log_odds, thresholds[:5])
    # TP + FP + TN + FN = known voxels, for every threshold.
    assert np.all(many.sum(axis=1) == np.sum(clf.labels_ != UNKNOWN))
    # CSR candidates of each map voxel: the GT-occupied ones among its 27, in query order.
    gt = {tuple(k) for k in clf.occupied_keys_.astype(int)}
    for v in range(0, len(keys), 7):
        ids = clf.candidate_ids_[clf.candidate_indptr_[v]:clf.candidate_indptr_[v + 1]]
        expected = [tuple(k) for k in (keys[v].astype(int) + NEIGHBOUR_OFFSETS) if tuple(k) in gt]
        if clf.labels_[v] == UNKNOWN:
            expected = []
        assert [tuple(k) for k in clf.occupied_keys_[ids].astype(int)] == expected


def test_bad_input():
    info = scene([dot_box(0, 0, 0)])
    keys = keys_of([(0, 0, 0), (1, 0, 0)])
    with pytest.raises(InputError, match="unique"):
        Classifier(keys_of([(0, 0, 0), (0, 0, 0)]), info, RES)
    clf = Classifier(keys, info, RES)
    with pytest.raises(InputError, match=r"\(0, 1\)"):
        clf.counts_from_log_odds(np.zeros(2, np.float32), 1.0)
    with pytest.raises(InputError, match="expected 2 voxels"):
        clf.counts(np.zeros(3, bool))
    with pytest.raises(InputError, match="resolution"):
        Classifier(keys, info, -0.1)


# ----------------------------------------------------------------------------------------------- CLI

def write_dataset(directory, info):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "dataset.yaml").write_text(dump_dataset(info))
    return directory


def test_cli_rejects_bad_threshold_before_reading(tmp_path, capsys):
    data = write_dataset(tmp_path / "ds", scene([dot_box(0, 0, 0)]))
    assert main(["eval", str(tmp_path / "missing.ot"), "--dataset", str(data), "--threshold", "1.5"]) == 2
    assert "--threshold" in capsys.readouterr().err


def test_cli_dataset_error_names_the_file(tmp_path, capsys):
    (tmp_path / "ds").mkdir()
    (tmp_path / "ds" / "dataset.yaml").write_text("name: x\n")
    assert main(["eval", str(tmp_path / "m.ot"), "--dataset", str(tmp_path / "ds"), "--threshold", "0.5"]) == 2
    assert "dataset.yaml" in capsys.readouterr().err


needs_octomap_io = pytest.mark.skipif(importlib.util.find_spec("octotune.octomap_io") is None,
                                      reason="octotune.octomap_io (read_ot) is not written yet")


@pytest.fixture
def small_ot(tmp_path):
    """A real .ot from OctoMap's own tools: one scan of a few points in front of the sensor."""
    if not all(shutil.which(t) for t in ("log2graph", "graph2tree", "convert_octree")):
        pytest.skip("octomap-tools (log2graph, graph2tree, convert_octree) not installed")
    points = [(x * 0.1 + 0.05, y * 0.1 + 0.05, 1.05) for x in range(-2, 3) for y in range(-1, 2)]
    log = "NODE 0 0 0 0 0 0\n" + "".join(f"{x} {y} {z}\n" for x, y, z in points)
    (tmp_path / "scan.log").write_text(log)
    for command in (["log2graph", "scan.log", "scan.graph"],
                    ["graph2tree", "-i", "scan.graph", "-o", "map.bt", "-res", "0.1"],  # always binary
                    ["convert_octree", "map.bt", "map.ot"]):
        subprocess.run(command, cwd=tmp_path, check=True, capture_output=True)
    return tmp_path / "map.ot"


@needs_octomap_io
def test_cli_on_a_real_ot(small_ot, tmp_path, capsys):
    from octotune.octomap_io import read_ot

    tree = read_ot(small_ot)
    info = scene([Box(np.array([0.0, 0.0, 1.2]), np.array([0.6, 0.4, 0.3]), np.eye(3))])
    data = write_dataset(tmp_path / "ds", info)
    assert main(["eval", str(small_ot), "--dataset", str(data), "--threshold", "0.5", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = reference_counts(tree.keys, tree.log_odds, info, RES, 0.5)
    assert [printed[k] for k in ("TP", "FP", "TN", "FN")] == expected
    assert printed["TP"] > 0 and printed["TN"] > 0                # the scan's endpoints meet the box face
    assert main(["eval", str(small_ot), "--dataset", str(data), "--threshold", "0.5"]) == 0
    lines = dict(line.split("\t") for line in capsys.readouterr().out.splitlines())
    assert int(lines["TP"]) == expected[0] and set(lines) == {"TP", "FP", "TN", "FN", "TPR", "FDR"}
    assert main(["eval", str(small_ot), "--dataset", str(data), "--threshold", "0.5",
                 "--resolution", "0.05"]) == 2
    assert "resolution" in capsys.readouterr().err
