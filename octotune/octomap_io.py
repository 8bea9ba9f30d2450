"""OctoMap 1.9 file formats: binary scan graphs (``.graph``), full octrees (``.ot``), binary maps (``.bt``).

Layouts (all little-endian, as OctoMap writes them on x86-64):

``.graph`` (``ScanGraph::writeBinary``)
    ``uint32 n_nodes``; per node: ``uint32 n_points``, ``n_points`` x (``int32 3``, ``3 x float64``),
    the pose = translation (``int32 3``, ``3 x float64``) + quaternion (``int32 4``, ``4 x float64`` in the
    order w, x, y, z), ``uint32 id``; then ``uint32 n_edges``; per edge: ``uint32 first``,
    ``uint32 second``, a pose as above, ``float64 weight``.  OctoMap keeps every value as float32, so
    points are returned as float32 exactly as OctoMap sees them.
``.ot`` (``AbstractOcTree::write``)
    a text header (``# Octomap OcTree file``, ``id OcTree``, ``size <nodes>``, ``res <metres>``,
    ``data``), then every node in depth-first pre-order: ``float32 log_odds``, ``uint8`` child mask
    (bit i set = child i exists).  Child i of a node at depth d holds the keys whose bit ``15 - d`` is
    ``i & 1`` in x, ``i >> 1 & 1`` in y, ``i >> 2`` in z.  Inner nodes hold the max of their children.
``.bt`` (``AbstractOccupancyOcTree::writeBinary``)
    the same header (first line ``# Octomap OcTree binary file``), then every inner node in pre-order
    as two bytes of 2-bit child codes (``01`` occupied leaf, ``10`` free leaf, ``11`` inner, ``00``
    unknown) after a maximum-likelihood conversion and pruning.

Voxel keys are OctoMap's ``OcTreeKey``: ``key = floor(coordinate / resolution) + 32768`` (uint16), the
voxel centre is ``(key - 32768 + 0.5) * resolution``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from .errors import InputError
from .fileio import atomic_open
from .logodds import logodds

TREE_DEPTH = 16
TREE_MAX_VAL = 32768
OT_HEADER = "# Octomap OcTree file"
BT_HEADER = "# Octomap OcTree binary file"
_HEADER_COMMENT = "\n# (feel free to add / change comments, but leave the first line as it is!)\n#\n"
#: OctoMap's default clamping, which ``OcTree::readBinary`` gives to free / occupied leaves of a .bt.
BT_FREE_LOG_ODDS = logodds(0.1192)
BT_OCCUPIED_LOG_ODDS = logodds(0.971)


# ----------------------------------------------------------------------------------------------------
# Scan graphs
# ----------------------------------------------------------------------------------------------------

@dataclass
class ScanNode:
    """One scan of a scan graph: a point cloud and the 6D pose it was taken from.

    Attributes
    ----------
    translation : float64 (3,)
        Pose translation in metres, as stored (OctoMap uses it as float32).
    rotation : float64 (4,)
        Pose rotation as a quaternion (w, x, y, z), as stored; identity = (1, 0, 0, 0).
    points : float32 (N, 3)
        Points in metres, in the scan frame (``graph2tree``) or already global (``graph2tree -g``,
        where the pose translation is the sensor origin and the rotation is the identity).
    id : int
        Node id stored in the file.
    """

    translation: np.ndarray
    rotation: np.ndarray
    points: np.ndarray
    id: int = 0

    def __post_init__(self):
        self.translation = np.asarray(self.translation, dtype=np.float64).reshape(3)
        self.rotation = np.asarray(self.rotation, dtype=np.float64).reshape(4)
        self.points = np.ascontiguousarray(np.asarray(self.points, dtype=np.float32).reshape(-1, 3))

    @classmethod
    def from_global(cls, origin, points, id=0):
        """A scan of already-global ``points`` (N, 3) seen from ``origin`` (3,): identity rotation."""
        return cls(origin, (1.0, 0.0, 0.0, 0.0), points, id)


def as_scan_nodes(scans) -> list[ScanNode]:
    """``scans`` as a list of ScanNode; (origin (3,), points (N, 3)) pairs become global scans
    (:meth:`ScanNode.from_global`, ids in order)."""
    return [scan if isinstance(scan, ScanNode) else ScanNode.from_global(scan[0], scan[1], id=index)
            for index, scan in enumerate(scans)]


_POINT = np.dtype([("n", "<i4"), ("xyz", "<f8", (3,))])
_POSE = struct.Struct("<i3di4d")
_EDGE = struct.Struct("<II" + "i3di4d" + "d")


def read_graph(path) -> list[ScanNode]:
    """Read an OctoMap binary scan graph (``.graph``) into a list of :class:`ScanNode` in file order.

    Edges are checked for completeness and dropped (graph2tree ignores them).  A truncated or corrupt
    file, or a graph without scans, raises :class:`InputError` naming the file.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read scan graph: {exc.strerror}") from None

    def need(offset, size, what):
        if offset + size > len(data):
            raise InputError(f"{path}: truncated scan graph: {what} at byte {offset} needs {size} bytes, "
                             f"the file has {len(data)}")

    need(0, 4, "node count")
    (n_nodes,) = struct.unpack_from("<I", data, 0)
    if n_nodes == 0:
        raise InputError(f"{path}: scan graph has no scans")
    offset = 4
    scans = []
    for index in range(n_nodes):
        need(offset, 4, f"point count of scan {index}")
        (n_points,) = struct.unpack_from("<I", data, offset)
        offset += 4
        need(offset, n_points * _POINT.itemsize + _POSE.size + 4, f"scan {index} ({n_points} points)")
        records = np.frombuffer(data, dtype=_POINT, count=n_points, offset=offset)
        offset += n_points * _POINT.itemsize
        n3, tx, ty, tz, n4, qw, qx, qy, qz = _POSE.unpack_from(data, offset)
        offset += _POSE.size
        (node_id,) = struct.unpack_from("<I", data, offset)
        offset += 4
        if n_points and np.any(records["n"] != 3) or n3 != 3 or n4 != 4:
            raise InputError(f"{path}: corrupt scan graph: scan {index} has vectors that are not 3D "
                             f"or a quaternion that is not 4D")
        scans.append(ScanNode((tx, ty, tz), (qw, qx, qy, qz), records["xyz"].astype(np.float32), node_id))
    need(offset, 4, "edge count")
    (n_edges,) = struct.unpack_from("<I", data, offset)
    offset += 4
    need(offset, n_edges * _EDGE.size, f"{n_edges} edges")
    offset += n_edges * _EDGE.size
    if offset != len(data):
        raise InputError(f"{path}: corrupt scan graph: {len(data) - offset} unexpected bytes after the edges")
    return scans


def write_graph(path, scans) -> None:
    """Write ``scans`` as an OctoMap binary scan graph, atomically.

    ``scans``: iterable of :class:`ScanNode` or of (origin, points) pairs of global points (see
    :func:`as_scan_nodes`).  Points are written as the float32 values OctoMap will use; node ids are
    the stored ids; no edges.
    """
    scans = as_scan_nodes(scans)
    if not scans:
        raise InputError(f"{path}: refusing to write a scan graph without scans")
    with atomic_open(path, "wb") as handle:
        handle.write(struct.pack("<I", len(scans)))
        for scan in scans:
            points = np.asarray(scan.points, dtype=np.float32).reshape(-1, 3)
            records = np.empty(len(points), dtype=_POINT)
            records["n"] = 3
            records["xyz"] = points.astype(np.float64)
            handle.write(struct.pack("<I", len(points)))
            handle.write(records.tobytes())
            handle.write(_POSE.pack(3, *map(float, scan.translation), 4, *map(float, scan.rotation)))
            handle.write(struct.pack("<I", int(scan.id)))
        handle.write(struct.pack("<I", 0))


# ----------------------------------------------------------------------------------------------------
# Octrees
# ----------------------------------------------------------------------------------------------------

@dataclass
class OcTreeVoxels:
    """The leaves of an occupancy octree, every pruned leaf expanded to the finest level (depth 16).

    Attributes
    ----------
    resolution : float
        Voxel edge length in metres.
    keys : uint16 (V, 3)
        OctoMap keys (x, y, z) of the voxels, sorted ascending by (x, y, z), unique.
    log_odds : float32 (V,)
        Log-odds occupancy of each voxel; occupied when ``>= logodds(p_t)``.
    """

    resolution: float
    keys: np.ndarray
    log_odds: np.ndarray = field(repr=False)

    def __len__(self):
        return len(self.keys)

    def centers(self) -> np.ndarray:
        """Voxel centres in metres, float64 (V, 3), as OctoMap's ``keyToCoord``."""
        return (self.keys.astype(np.float64) - TREE_MAX_VAL + 0.5) * self.resolution

    def occupied(self, p_t=0.5) -> np.ndarray:
        """bool (V,): ``log_odds >= logodds(p_t)`` (float32), as ``isNodeOccupied``."""
        return self.log_odds >= logodds(p_t)


def _spread_bits(v):
    """uint64 array: bit b of ``v`` (16-bit) moved to bit 3b."""
    v = v.astype(np.uint64) & np.uint64(0xFFFF)
    for shift, mask in ((16, 0x0000FF0000FF), (8, 0x00F00F00F00F), (4, 0x0C30C30C30C3), (2, 0x249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def _compact_bits(v):
    """Inverse of :func:`_spread_bits`: uint16 from every third bit of ``v``."""
    v = v & np.uint64(0x249249249249)
    for shift, mask in ((2, 0x0C30C30C30C3), (4, 0x00F00F00F00F), (8, 0x0000FF0000FF), (16, 0xFFFF)):
        v = (v | (v >> np.uint64(shift))) & np.uint64(mask)
    return v.astype(np.uint16)


def keys_to_morton(keys):
    """uint64 (V,) depth-16 octree path of keys (V, 3): 3 bits per level, child index x + 2y + 4z."""
    keys = np.asarray(keys)
    return _spread_bits(keys[:, 0]) | (_spread_bits(keys[:, 1]) << np.uint64(1)) | (
        _spread_bits(keys[:, 2]) << np.uint64(2))


def morton_to_keys(codes):
    """uint16 (V, 3) keys of depth-16 octree paths ``codes`` (V,) uint64."""
    codes = np.asarray(codes, dtype=np.uint64)
    return np.stack([_compact_bits(codes), _compact_bits(codes >> np.uint64(1)),
                     _compact_bits(codes >> np.uint64(2))], axis=1)


def sort_keys(keys, *values):
    """Sort keys (V, 3) ascending by (x, y, z) and apply the same order to ``values``."""
    keys = np.asarray(keys, dtype=np.uint16)
    order = np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))
    return (keys[order],) + tuple(np.asarray(v)[order] for v in values)


def _check_voxels(path, keys, values):
    keys = np.ascontiguousarray(keys, dtype=np.uint16).reshape(-1, 3)
    values = np.ascontiguousarray(values).reshape(-1)
    if len(values) != len(keys):
        raise InputError(f"{path}: {len(keys)} keys but {len(values)} values")
    codes = keys_to_morton(keys)
    order = np.argsort(codes, kind="stable")
    codes, values = codes[order], values[order]
    if len(codes) > 1 and np.any(codes[1:] == codes[:-1]):
        raise InputError(f"{path}: duplicate voxel keys")
    return codes, values


def _build_pruned_tree(codes, values):
    """The octree OctoMap holds for voxels ``codes`` (sorted, unique, non-empty uint64 depth-16 paths)
    with ``values``.

    Bottom-up: 8 existing sibling leaves with equal values collapse into their parent (``pruneNode``);
    an inner node holds the max of its children (``updateOccupancyChildren``).  Returns the nodes in
    depth-first pre-order as (depth int8, path uint64 at that depth, value, child mask uint8), each
    (n_nodes,).
    """
    levels = []  # per depth, deepest first: (depth, codes, values, child mask)
    cur_codes, cur_values = codes, values
    cur_mask = np.zeros(len(codes), dtype=np.uint8)  # 0 = leaf
    for depth in range(TREE_DEPTH, 0, -1):
        parents = cur_codes >> np.uint64(3)
        starts = np.flatnonzero(np.r_[True, parents[1:] != parents[:-1]])  # sibling groups
        group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(parents)]))
        child_bits = np.left_shift(np.uint8(1), (cur_codes & np.uint64(7)).astype(np.uint8))
        same_leaf = (cur_mask == 0) & (cur_values == cur_values[starts][group])
        collapse = (np.diff(np.r_[starts, len(parents)]) == 8) & np.logical_and.reduceat(same_leaf, starts)
        keep = ~collapse[group]
        levels.append((depth, cur_codes[keep], cur_values[keep], cur_mask[keep]))
        cur_codes = parents[starts]
        cur_values = np.maximum.reduceat(cur_values, starts)  # collapsed: the children's common value
        cur_mask = np.where(collapse, np.uint8(0), np.bitwise_or.reduceat(child_bits, starts)).astype(np.uint8)
    levels.append((0, cur_codes, cur_values, cur_mask))
    depth = np.concatenate([np.full(len(c), d, dtype=np.int8) for d, c, _, _ in levels])
    padded = np.concatenate([c << np.uint64(3 * (TREE_DEPTH - d)) for d, c, _, _ in levels])
    path = np.concatenate([c for _, c, _, _ in levels])
    value = np.concatenate([v for _, _, v, _ in levels])
    mask = np.concatenate([m for _, _, _, m in levels])
    order = np.lexsort((depth, padded))  # pre-order: a node's path sorts before its descendants'
    return depth[order], path[order], value[order], mask[order]


def _header(first_line, n_nodes, resolution):
    # OctoMap streams the resolution with the default precision (6 significant digits, like %g).
    return (f"{first_line}{_HEADER_COMMENT}id OcTree\nsize {n_nodes}\nres {resolution:g}\ndata\n").encode()


def write_ot(path, resolution, keys, log_odds) -> None:
    """Write voxels as an OctoMap ``.ot`` (OcTree), pruned and with inner values as OctoMap has them.

    Parameters
    ----------
    resolution : float, metres
    keys : uint16 (V, 3), unique (any order)
    log_odds : float32 (V,)
    """
    codes, values = _check_voxels(path, keys, np.asarray(log_odds, dtype=np.float32))
    with atomic_open(path, "wb") as handle:
        if len(codes) == 0:
            handle.write(_header(OT_HEADER, 0, resolution))
            return
        _, _, value, mask = _build_pruned_tree(codes, values)
        records = np.empty(len(value), dtype=[("v", "<f4"), ("m", "u1")])
        records["v"], records["m"] = value, mask
        handle.write(_header(OT_HEADER, len(value), resolution))
        handle.write(records.tobytes())


def write_bt(path, resolution, keys, occupied) -> None:
    """Write voxels as an OctoMap ``.bt`` (maximum-likelihood binary tree, pruned as OctoMap does).

    ``occupied`` bool (V,) is the maximum-likelihood state, e.g. ``log_odds >= logodds(p_t)``.
    """
    codes, values = _check_voxels(path, keys, np.asarray(occupied, dtype=bool).astype(np.uint8))
    with atomic_open(path, "wb") as handle:
        if len(codes) == 0:
            handle.write(_header(BT_HEADER, 0, resolution))
            return
        depth, node_path, value, mask = _build_pruned_tree(codes, values)
        # child i of a node sets bits (2i, 2i+1) of its parent's 16-bit word: 11 inner, 10 occupied
        # leaf (bit 2i+1), 01 free leaf (bit 2i); missing children stay 00
        child_code = np.where(mask == 0, np.where(value > 0, 2, 1), 3).astype(np.uint32)
        slot = (node_path & np.uint64(7)).astype(np.uint32)
        words = np.zeros(len(depth), dtype=np.uint32)
        np.add.at(words, _parent_index(depth)[1:], child_code[1:] << (2 * slot[1:]))
        written = np.flatnonzero((mask != 0) | (depth == 0))  # the root's record is always written
        handle.write(_header(BT_HEADER, len(depth), resolution))
        handle.write(words[written].astype("<u2").tobytes())


@numba.njit(cache=True)
def _parent_index(depth):
    """Index of each pre-order node's parent (-1 for the root)."""
    parent = np.full(len(depth), -1, dtype=np.int64)
    stack = np.empty(TREE_DEPTH + 2, dtype=np.int64)
    for i in range(len(depth)):
        d = depth[i]
        if d > 0:
            parent[i] = stack[d - 1]
        stack[d] = i
    return parent


def _read_header(path, data, first_line):
    """Parse an OctoMap tree header; returns (id, n_nodes, resolution, offset of the data)."""
    newline = data.find(b"\n")
    if newline < 0 or not data[:newline].decode("latin-1").startswith(first_line):
        raise InputError(f"{path}: not an OctoMap file: the first line does not start with '{first_line}'")
    offset, tree_id, size, res = newline + 1, None, None, None
    while True:
        end = data.find(b"\n", offset)
        if end < 0:
            raise InputError(f"{path}: corrupt OctoMap header: no 'data' line")
        tokens = data[offset:end].decode("latin-1").split()
        offset = end + 1
        if not tokens or tokens[0].startswith("#"):
            continue
        if tokens[0] == "data":
            break
        try:
            if tokens[0] == "id":
                tree_id = tokens[1]
            elif tokens[0] == "size":
                size = int(tokens[1])
            elif tokens[0] == "res":
                res = float(tokens[1])
        except (IndexError, ValueError):
            raise InputError(f"{path}: corrupt OctoMap header line {' '.join(tokens)!r}") from None
    if tree_id == "1":  # OctoMap's deprecated id for OcTree
        tree_id = "OcTree"
    if tree_id != "OcTree":
        raise InputError(f"{path}: octree type {tree_id!r} is not supported (only OcTree)")
    if size is None or size < 0:
        raise InputError(f"{path}: corrupt OctoMap header: missing or negative 'size'")
    if res is None or not res > 0:
        raise InputError(f"{path}: corrupt OctoMap header: missing or non-positive 'res'")
    return tree_id, size, res, offset


@numba.njit(cache=True)
def _parse_ot_nodes(masks):
    """Walk the pre-order child masks of a .ot; returns (leaf node index, leaf depth, leaf path) and the
    number of nodes the tree uses (-1: the stream ends inside the tree; -2: a leaf level node has
    children)."""
    n = len(masks)
    leaf_node = np.empty(n, dtype=np.int64)
    leaf_depth = np.empty(n, dtype=np.int64)
    leaf_code = np.empty(n, dtype=np.uint64)
    stack_depth = np.empty(8 * (TREE_DEPTH + 1) + 1, dtype=np.int64)
    stack_code = np.empty(8 * (TREE_DEPTH + 1) + 1, dtype=np.uint64)
    stack_depth[0] = 0
    stack_code[0] = 0
    top = 1
    used = 0
    n_leaves = 0
    while top > 0:
        if used >= n:
            return leaf_node[:0], leaf_depth[:0], leaf_code[:0], -1
        top -= 1
        d = stack_depth[top]
        c = stack_code[top]
        m = masks[used]
        if m == 0:
            leaf_node[n_leaves] = used
            leaf_depth[n_leaves] = d
            leaf_code[n_leaves] = c
            n_leaves += 1
        else:
            if d >= TREE_DEPTH:
                return leaf_node[:0], leaf_depth[:0], leaf_code[:0], -2
            for k in range(7, -1, -1):  # pushed in reverse so that child 0 is read first
                if (m >> k) & 1:
                    stack_depth[top] = d + 1
                    stack_code[top] = (c << np.uint64(3)) | np.uint64(k)
                    top += 1
        used += 1
    return leaf_node[:n_leaves], leaf_depth[:n_leaves], leaf_code[:n_leaves], used


@numba.njit(cache=True)
def _parse_bt_nodes(data):
    """Walk the 2-byte records of a .bt; returns (leaf depth, leaf path, leaf occupied), the number of
    bytes and nodes used (bytes -1: the stream ends inside the tree; -2: children below the leaf level)."""
    n_records = len(data) // 2
    cap = 8 * n_records + 1
    leaf_depth = np.empty(cap, dtype=np.int64)
    leaf_code = np.empty(cap, dtype=np.uint64)
    leaf_occ = np.empty(cap, dtype=np.bool_)
    stack_depth = np.empty(8 * (TREE_DEPTH + 1) + 1, dtype=np.int64)
    stack_code = np.empty(8 * (TREE_DEPTH + 1) + 1, dtype=np.uint64)
    stack_depth[0] = 0
    stack_code[0] = 0
    top = 1
    used = 0
    n_leaves = 0
    n_nodes = 1
    while top > 0:
        if used >= n_records:
            return leaf_depth[:0], leaf_code[:0], leaf_occ[:0], -1, 0
        top -= 1
        d = stack_depth[top]
        c = stack_code[top]
        word = np.int64(data[2 * used]) | (np.int64(data[2 * used + 1]) << 8)
        used += 1
        if d >= TREE_DEPTH and word != 0:
            return leaf_depth[:0], leaf_code[:0], leaf_occ[:0], -2, 0
        for k in range(8):
            b = (word >> (2 * k)) & 3
            if b == 1 or b == 2:  # bit 2k set alone = free leaf, bit 2k+1 alone = occupied leaf
                leaf_depth[n_leaves] = d + 1
                leaf_code[n_leaves] = (c << np.uint64(3)) | np.uint64(k)
                leaf_occ[n_leaves] = b == 2
                n_leaves += 1
                n_nodes += 1
        for k in range(7, -1, -1):
            if ((word >> (2 * k)) & 3) == 3:
                stack_depth[top] = d + 1
                stack_code[top] = (c << np.uint64(3)) | np.uint64(k)
                top += 1
                n_nodes += 1
    return leaf_depth[:n_leaves], leaf_code[:n_leaves], leaf_occ[:n_leaves], 2 * used, n_nodes


#: Refuse to expand pruned leaves into more voxels than this (a pruned depth-0 root is 2^48 voxels).
MAX_EXPANDED_VOXELS = 200_000_000


def _expand_leaves(path, depth, codes, values):
    """Expand leaves at ``depth`` < 16 into all their depth-16 voxels; returns sorted keys and values."""
    shift = (3 * (TREE_DEPTH - depth)).astype(np.uint64)
    counts = np.left_shift(np.uint64(1), shift)
    total = int(counts.sum()) if len(counts) else 0
    if total > MAX_EXPANDED_VOXELS:
        raise InputError(f"{path}: expanding pruned leaves would give {total} voxels "
                         f"(limit {MAX_EXPANDED_VOXELS})")
    base = np.repeat(codes << shift, counts.astype(np.int64))
    start = np.repeat(np.cumsum(counts) - counts, counts.astype(np.int64))
    full = base + (np.arange(total, dtype=np.uint64) - start)
    keys = morton_to_keys(full)
    keys, vals = sort_keys(keys, np.repeat(values, counts.astype(np.int64)))
    return keys, vals


def read_ot(path) -> OcTreeVoxels:
    """Read an OctoMap ``.ot`` (OcTree): every leaf, pruned leaves expanded to depth 16.

    Corrupt or truncated files raise :class:`InputError` naming the file.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read octree: {exc.strerror}") from None
    _, size, res, offset = _read_header(path, data, OT_HEADER)
    if size == 0:
        return OcTreeVoxels(res, np.zeros((0, 3), np.uint16), np.zeros(0, np.float32))
    if len(data) - offset < 5 * size:
        raise InputError(f"{path}: truncated octree: header says {size} nodes ({5 * size} bytes), "
                         f"the file has {len(data) - offset} bytes of data")
    if len(data) - offset > 5 * size:
        raise InputError(f"{path}: corrupt octree: {len(data) - offset - 5 * size} bytes after {size} nodes")
    records = np.frombuffer(data, dtype=[("v", "<f4"), ("m", "u1")], count=size, offset=offset)
    leaf_node, leaf_depth, leaf_code, used = _parse_ot_nodes(np.ascontiguousarray(records["m"]))
    if used == -1:
        raise InputError(f"{path}: corrupt octree: the node stream ends inside the tree ({size} nodes)")
    if used == -2:
        raise InputError(f"{path}: corrupt octree: a node at the finest level has children")
    if used != size:
        raise InputError(f"{path}: corrupt octree: the tree has {used} nodes, the header says {size}")
    values = records["v"][leaf_node].astype(np.float32)
    keys, values = _expand_leaves(path, leaf_depth, leaf_code, values)
    return OcTreeVoxels(res, keys, values)


def read_bt(path) -> OcTreeVoxels:
    """Read an OctoMap ``.bt`` (maximum-likelihood binary tree), pruned leaves expanded to depth 16.

    Log-odds are those ``OcTree::readBinary`` assigns: OctoMap's default clamping bounds,
    ``logodds(0.971)`` for occupied and ``logodds(0.1192)`` for free leaves.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read binary octree: {exc.strerror}") from None
    _, size, res, offset = _read_header(path, data, BT_HEADER)
    if size == 0:
        return OcTreeVoxels(res, np.zeros((0, 3), np.uint16), np.zeros(0, np.float32))
    body = np.frombuffer(data, dtype=np.uint8, offset=offset)
    leaf_depth, leaf_code, leaf_occ, used, n_nodes = _parse_bt_nodes(body)
    if used == -1:
        raise InputError(f"{path}: truncated binary octree: the data ends inside the tree")
    if used == -2:
        raise InputError(f"{path}: corrupt binary octree: a node at the finest level has children")
    if n_nodes != size:
        raise InputError(f"{path}: corrupt binary octree: the tree has {n_nodes} nodes, the header says {size}")
    if used != len(body):
        raise InputError(f"{path}: corrupt binary octree: {len(body) - used} bytes after the tree")
    values = np.where(leaf_occ, BT_OCCUPIED_LOG_ODDS, BT_FREE_LOG_ODDS).astype(np.float32)
    keys, values = _expand_leaves(path, leaf_depth, leaf_code, values)
    return OcTreeVoxels(res, keys, values)
