"""OctoMap file formats against OctoMap's own tools (graph2tree, convert_octree) and real files."""

import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from octotune.errors import InputError
from octotune.octomap_io import (ScanNode, keys_to_morton, morton_to_keys, read_bt, read_graph, read_ot,
                                 write_bt, write_graph, write_ot)

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "octomap"
SPHERICAL = DATA / "spherical_scan.graph"
GEB079 = DATA / "geb079.bt"
needs_octomap = pytest.mark.skipif(shutil.which("graph2tree") is None or shutil.which("convert_octree") is None,
                                   reason="OctoMap's tools (octomap-tools) are not installed")


def _graph2tree(graph, workdir, *extra):
    subprocess.run(["graph2tree", "-i", str(graph), "-o", str(workdir / "map.bt"), *extra],
                   check=True, capture_output=True)
    return workdir / "map.bt.ot", workdir / "map.bt"


@pytest.fixture(scope="module")
def spherical_maps(tmp_path_factory):
    work = tmp_path_factory.mktemp("g2t")
    return _graph2tree(SPHERICAL, work, "-res", "0.1", "-m", "4")


# ---------------------------------------------------------------------------------------------- graphs

def test_read_graph_spherical_scan_matches_an_independent_parse():
    scans = read_graph(SPHERICAL)
    raw = SPHERICAL.read_bytes()
    (n_nodes, n_points) = struct.unpack_from("<II", raw, 0)
    assert len(scans) == n_nodes == 1
    scan = scans[0]
    assert scan.points.shape == (n_points, 3) and scan.points.dtype == np.float32
    # point 0 and the last point, parsed by hand: int32 3 then three doubles each
    first = struct.unpack_from("<i3d", raw, 8)
    last = struct.unpack_from("<i3d", raw, 8 + 28 * (n_points - 1))
    np.testing.assert_array_equal(scan.points[0], np.float32(first[1:]))
    np.testing.assert_array_equal(scan.points[-1], np.float32(last[1:]))
    pose = struct.unpack_from("<i3di4d", raw, 8 + 28 * n_points)
    np.testing.assert_array_equal(scan.translation, pose[1:4])
    np.testing.assert_array_equal(scan.rotation, pose[5:9])


def test_write_graph_reproduces_octomaps_file_byte_for_byte(tmp_path):
    out = tmp_path / "copy.graph"
    write_graph(out, read_graph(SPHERICAL))
    assert out.read_bytes() == SPHERICAL.read_bytes()


@needs_octomap
def test_graph2tree_reads_written_graph(tmp_path):
    rng = np.random.default_rng(3)
    scans = [ScanNode.from_global((0.0, 0.0, 0.0), rng.uniform(-2, 2, (200, 3)), id=i) for i in range(3)]
    write_graph(tmp_path / "s.graph", scans)
    result = subprocess.run(["graph2tree", "-i", str(tmp_path / "s.graph"), "-o", str(tmp_path / "m.bt"), "-g"],
                            check=True, capture_output=True, text=True)
    assert "Data points in graph: 600" in result.stdout
    back = read_graph(tmp_path / "s.graph")
    assert [s.id for s in back] == [0, 1, 2]
    np.testing.assert_array_equal(back[2].points, scans[2].points)


def test_write_graph_accepts_origin_points_pairs(tmp_path):
    points = np.array([[1.0, 2.0, 3.0], [0.1, 0.2, 0.3]])
    write_graph(tmp_path / "pairs.graph", [((0.5, 0.0, -1.0), points), ((0.0, 0.0, 0.0), points[:1])])
    back = read_graph(tmp_path / "pairs.graph")
    assert [s.id for s in back] == [0, 1]
    np.testing.assert_array_equal(back[0].translation, [0.5, 0.0, -1.0])
    np.testing.assert_array_equal(back[0].rotation, [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(back[0].points, points.astype(np.float32))
    assert back[1].points.shape == (1, 3)


def test_truncated_graph_is_an_input_error_naming_the_file(tmp_path):
    raw = SPHERICAL.read_bytes()
    for cut in (2, 100, len(raw) - 10):
        bad = tmp_path / f"cut{cut}.graph"
        bad.write_bytes(raw[:cut])
        with pytest.raises(InputError, match=f"cut{cut}.graph.*truncated"):
            read_graph(bad)


def test_empty_and_corrupt_graphs_are_input_errors(tmp_path):
    empty = tmp_path / "empty.graph"
    empty.write_bytes(struct.pack("<II", 0, 0))
    with pytest.raises(InputError, match="empty.graph.*no scans"):
        read_graph(empty)
    raw = bytearray(SPHERICAL.read_bytes())
    raw[8:12] = struct.pack("<i", 7)  # first point claims 7 components
    corrupt = tmp_path / "corrupt.graph"
    corrupt.write_bytes(bytes(raw))
    with pytest.raises(InputError, match="corrupt.graph.*not 3D"):
        read_graph(corrupt)
    trailing = tmp_path / "trailing.graph"
    trailing.write_bytes(SPHERICAL.read_bytes() + b"junk")
    with pytest.raises(InputError, match="trailing.graph.*unexpected bytes"):
        read_graph(trailing)
    with pytest.raises(InputError, match="missing.graph"):
        read_graph(tmp_path / "missing.graph")


# ----------------------------------------------------------------------------------------------- trees

def test_morton_round_trip_and_child_order():
    rng = np.random.default_rng(0)
    keys = rng.integers(0, 1 << 16, (1000, 3)).astype(np.uint16)
    np.testing.assert_array_equal(morton_to_keys(keys_to_morton(keys)), keys)
    # OctoMap's child index at the top level: bit 15 of x -> 1, of y -> 2, of z -> 4
    top = keys_to_morton(np.array([[1 << 15, 0, 0], [0, 1 << 15, 0], [0, 0, 1 << 15]])) >> np.uint64(45)
    np.testing.assert_array_equal(top, [1, 2, 4])


@needs_octomap
def test_read_ot_of_graph2tree_output_and_rewrite_is_byte_identical(spherical_maps, tmp_path):
    ot_path, bt_path = spherical_maps
    voxels = read_ot(ot_path)
    assert voxels.resolution == 0.1
    assert voxels.keys.dtype == np.uint16 and voxels.log_odds.dtype == np.float32
    order = np.lexsort((voxels.keys[:, 2], voxels.keys[:, 1], voxels.keys[:, 0]))
    np.testing.assert_array_equal(order, np.arange(len(voxels)))
    assert len(np.unique(voxels.keys, axis=0)) == len(voxels)
    # the map's values are sums of logodds(0.7) / logodds(0.4) clamped to OctoMap's defaults
    assert voxels.log_odds.min() >= np.float32(np.log(0.1192 / 0.8808))
    assert voxels.log_odds.max() <= np.float32(np.log(0.971 / 0.029))
    # pruning, inner node values and node order as OctoMap writes them
    write_ot(tmp_path / "again.ot", voxels.resolution, voxels.keys, voxels.log_odds)
    assert (tmp_path / "again.ot").read_bytes() == ot_path.read_bytes()
    # the .bt graph2tree wrote is the maximum-likelihood map of the same voxels
    binary = read_bt(bt_path)
    np.testing.assert_array_equal(binary.keys, voxels.keys)
    np.testing.assert_array_equal(binary.occupied(), voxels.occupied())
    write_bt(tmp_path / "again.bt", voxels.resolution, voxels.keys, voxels.occupied())
    assert (tmp_path / "again.bt").read_bytes() == bt_path.read_bytes()


@needs_octomap
def test_written_ot_round_trips_through_convert_octree(tmp_path):
    rng = np.random.default_rng(1)
    keys = np.unique(rng.integers(32700, 32840, (5000, 3)), axis=0).astype(np.uint16)
    values = rng.choice(np.float32([-2.0, -0.4, 0.85, 3.5]), len(keys))
    # a fully occupied 4x4x4 block whose 8-voxel octants must be pruned
    block = np.stack(np.meshgrid(*[np.arange(32800, 32804)] * 3, indexing="ij"), -1).reshape(-1, 3)
    keys = np.concatenate([keys[~np.isin(keys_to_morton(keys), keys_to_morton(block))], block]).astype(np.uint16)
    values = np.concatenate([values[: len(keys) - 64], np.full(64, np.float32(3.5))])
    write_ot(tmp_path / "mine.ot", 0.05, keys, values)
    subprocess.run(["convert_octree", str(tmp_path / "mine.ot"), str(tmp_path / "copy.ot")], check=True,
                   capture_output=True)
    assert (tmp_path / "copy.ot").read_bytes() == (tmp_path / "mine.ot").read_bytes()
    subprocess.run(["convert_octree", str(tmp_path / "mine.ot"), str(tmp_path / "copy.bt")], check=True,
                   capture_output=True)
    write_bt(tmp_path / "mine.bt", 0.05, keys, values >= 0)
    assert (tmp_path / "copy.bt").read_bytes() == (tmp_path / "mine.bt").read_bytes()
    back = read_ot(tmp_path / "copy.ot")
    order = np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))
    np.testing.assert_array_equal(back.keys, keys[order])
    np.testing.assert_array_equal(back.log_odds, values[order])
    assert back.resolution == 0.05


def test_pruning_of_eight_equal_siblings(tmp_path):
    # 8 children of one depth-15 node: the path root..depth 15 is 16 nodes, the 8 equal leaves collapse
    octant = np.array([[32768 + (i & 1), 32768 + (i >> 1 & 1), 32768 + (i >> 2)] for i in range(8)], np.uint16)
    write_ot(tmp_path / "equal.ot", 0.1, octant, np.full(8, 0.5, np.float32))
    assert b"\nsize 16\n" in (tmp_path / "equal.ot").read_bytes()
    values = np.full(8, 0.5, np.float32)
    values[5] = 1.25
    write_ot(tmp_path / "unequal.ot", 0.1, octant, values)
    raw = (tmp_path / "unequal.ot").read_bytes()
    assert b"\nsize 24\n" in raw
    nodes = np.frombuffer(raw[raw.index(b"data\n") + 5:], dtype=[("v", "<f4"), ("m", "u1")])
    assert np.all(nodes["v"][:16] == np.float32(1.25))  # inner nodes hold the max of their children
    assert nodes["m"][15] == 0xFF and np.all(nodes["m"][16:] == 0)
    np.testing.assert_array_equal(nodes["v"][16:], values)  # children in child-index order
    back = read_ot(tmp_path / "equal.ot")
    assert len(back) == 8 and np.all(back.log_odds == np.float32(0.5))


@needs_octomap
def test_read_bt_geb079_agrees_with_convert_octree(tmp_path):
    binary = read_bt(GEB079)
    assert binary.resolution == 0.08
    assert len(binary) > 100_000
    subprocess.run(["convert_octree", str(GEB079), str(tmp_path / "geb.ot")], check=True, capture_output=True)
    full = read_ot(tmp_path / "geb.ot")
    np.testing.assert_array_equal(binary.keys, full.keys)
    np.testing.assert_array_equal(binary.log_odds, full.log_odds)
    assert 0 < binary.occupied().sum() < len(binary)


def test_corrupt_trees_are_input_errors(tmp_path, spherical_maps):
    ot_path, bt_path = spherical_maps
    raw = ot_path.read_bytes()
    cases = {
        "notot.ot": b"hello\n" + raw,
        "truncated.ot": raw[:-7],
        "trailing.ot": raw + b"\x00" * 5,
        "color.ot": raw.replace(b"id OcTree", b"id ColorOcTree"),
        "nores.ot": raw.replace(b"res 0.1", b"res -1"),
        "nodata.ot": raw[: raw.index(b"data\n")],
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(InputError, match=name):
            read_ot(tmp_path / name)
    # a node stream whose masks promise more nodes than the file holds
    header_end = raw.index(b"data\n") + 5
    deep = bytearray(raw)
    deep[header_end + 4] = 0xFF  # root claims all 8 children
    (tmp_path / "masks.ot").write_bytes(bytes(deep))
    with pytest.raises(InputError, match="masks.ot.*(ends inside|nodes)"):
        read_ot(tmp_path / "masks.ot")
    braw = bt_path.read_bytes()
    (tmp_path / "truncated.bt").write_bytes(braw[:-3])
    with pytest.raises(InputError, match="truncated.bt"):
        read_bt(tmp_path / "truncated.bt")
    with pytest.raises(InputError, match="map.bt.ot.*not an OctoMap"):
        read_bt(ot_path)


def test_write_ot_rejects_duplicate_keys_and_leaves_no_file(tmp_path):
    keys = np.array([[1, 2, 3], [1, 2, 3]], np.uint16)
    with pytest.raises(InputError, match="duplicate"):
        write_ot(tmp_path / "dup.ot", 0.1, keys, np.zeros(2, np.float32))
    assert list(tmp_path.iterdir()) == []
