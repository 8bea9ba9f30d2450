"""Exact replay of OctoMap 1.9 maps for whole grids of sensor-model settings.

Which voxel receives a hit or a miss from which scan depends only on the points, the sensor origins,
the resolution and the max range, never on p_hit, p_miss or the clamping.  :func:`trace` casts the rays
once, exactly as ``OccupancyOcTreeBase::insertPointCloud`` / ``computeUpdate`` of OctoMap 1.9 (Debian's
octomap-tools 1.9.7, the reference) do; :func:`replay` then gives the final log-odds of every voxel for
any number of settings, bit-identical to ``graph2tree``:

- per scan, every ray from the origin to a point adds its free keys (3D DDA of
  ``OcTreeBaseImpl::computeRayKeys``: the origin's cell up to, not including, the end cell, with its
  float/double mix); the end point's cell is a hit;
- a point farther than ``max_range`` (``(p - origin).norm() > max_range``, float32 difference, double
  norm) is truncated to ``origin + direction * (float) max_range`` and gives free keys only;
- within a scan a voxel is updated once: a hit if any ray ended in it, else a miss;
- the update is ``value = clamp(value + l, l_min, l_max)`` in float32 (``updateNodeLogOdds``) with new
  voxels starting at 0, ``l`` = logodds(p_hit) or logodds(p_miss), bounds = logodds(p_min / p_max).
  OctoMap's early abort (no update when already at the bound in the update's direction) and its
  incremental pruning / expansion of equal siblings leave every voxel's value equal to this sum.

Points given in scan frames (``graph2tree`` without ``-g``) are transformed by the pose with OctoMap's
float32 quaternion arithmetic (``Pose6D::transform``), and the sensor origin becomes
``pose.transform(pose.inv().transform(pose.trans()))``, exactly as graph2tree computes it.

A :class:`Trace` stores, per voxel, its sequence of updates in scan order (1 = hit, 0 = miss; scans that
did not touch the voxel do not change its value and are not stored).  Identical sequences are stored
once, sorted lexicographically, so that :func:`replay_unique` shares the work of common prefixes: its
cost is the number of nodes of the prefix tree of the unique sequences, per setting.
"""

from __future__ import annotations

import io
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from .errors import InputError
from .fileio import atomic_path
from .logodds import logodds
from .octomap_io import ScanNode, as_scan_nodes

TRACE_FORMAT_VERSION = 1
_TREE_MAX_VAL = 32768


@dataclass
class Trace:
    """Which voxel got which updates, in scan order, for one cloud set.

    Attributes
    ----------
    resolution : float
        Voxel edge in metres.
    max_range : float
        Max range in metres (< 0: unlimited), as ``graph2tree -m``.
    global_coords : bool
        True if the points were taken as global (``graph2tree -g``), False if transformed by the poses.
    n_scans : int
        Number of scans inserted.
    keys : uint16 (V, 3)
        OctoMap keys of every voxel that received any update, sorted ascending by (x, y, z).
    sequence_id : int32 (V,)
        Index of each voxel's update sequence among the unique sequences.
    sequence_offsets : int64 (U + 1,)
        CSR offsets of the unique sequences into ``sequence_bits``; every sequence has >= 1 update.
    sequence_bits : uint8 (sum of lengths,)
        The updates of the unique sequences in scan order: 1 = hit, 0 = miss.  Sequences are sorted
        lexicographically (a prefix before its extensions).
    """

    resolution: float
    max_range: float
    global_coords: bool
    n_scans: int
    keys: np.ndarray
    sequence_id: np.ndarray
    sequence_offsets: np.ndarray
    sequence_bits: np.ndarray = field(repr=False)

    @property
    def n_voxels(self) -> int:
        return len(self.keys)

    @property
    def n_sequences(self) -> int:
        return len(self.sequence_offsets) - 1

    @property
    def sequence_lengths(self) -> np.ndarray:
        """int64 (U,): number of updates of each unique sequence."""
        return np.diff(self.sequence_offsets)

    def sequence(self, index) -> np.ndarray:
        """uint8 updates (1 hit, 0 miss) of unique sequence ``index``."""
        return self.sequence_bits[self.sequence_offsets[index]:self.sequence_offsets[index + 1]]

    def nbytes(self) -> int:
        """Memory held by the arrays, in bytes."""
        return sum(a.nbytes for a in (self.keys, self.sequence_id, self.sequence_offsets, self.sequence_bits))


# ----------------------------------------------------------------------------------------------------
# OctoMap's float32 pose arithmetic (octomath::Quaternion / Pose6D)
# ----------------------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Quaternion product (u, x, y, z) in float32, terms in OctoMap's order."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a2 * b3 - b2 * a3 + a0 * b1 + b0 * a1,
            a3 * b1 - b3 * a1 + a0 * b2 + b0 * a2,
            a1 * b2 - b1 * a2 + a0 * b3 + b0 * a3)


@numba.njit(cache=True)
def _qrotate(q0, q1, q2, q3, v0, v1, v2):
    """``Quaternion::rotate``: q * (0, v) * q.inv(), float32."""
    zero = np.float32(0.0)
    t0, t1, t2, t3 = _qmul(q0, q1, q2, q3, zero, v0, v1, v2)
    _, r1, r2, r3 = _qmul(t0, t1, t2, t3, q0, -q1, -q2, -q3)
    return r1, r2, r3


@numba.njit(cache=True)
def _transform_scan(points, translation, rotation):
    """Points (N, 3) float32 to the global frame and the sensor origin (3,) float32, as graph2tree.

    graph2tree: ``sensor_origin = pose.inv().transform(pose.trans())``, then ``scan->transform(pose)``
    and ``origin = pose.transform(sensor_origin)``.
    """
    t0, t1, t2 = translation[0], translation[1], translation[2]
    q0, q1, q2, q3 = rotation[0], rotation[1], rotation[2], rotation[3]
    # pose.inv(): rot = rot.inv().normalized(); trans = rot.rotate(-trans)
    i0, i1, i2, i3 = q0, -q1, -q2, -q3
    n = 0.0
    n += np.float64(i0 * i0)
    n += np.float64(i1 * i1)
    n += np.float64(i2 * i2)
    n += np.float64(i3 * i3)
    length = np.float32(math.sqrt(n))
    if np.float64(length) > 0.0:
        i0, i1, i2, i3 = i0 / length, i1 / length, i2 / length, i3 / length
    u0, u1, u2 = _qrotate(i0, i1, i2, i3, -t0, -t1, -t2)
    s0, s1, s2 = _qrotate(i0, i1, i2, i3, t0, t1, t2)
    s0, s1, s2 = s0 + u0, s1 + u1, s2 + u2
    o0, o1, o2 = _qrotate(q0, q1, q2, q3, s0, s1, s2)
    origin = np.empty(3, dtype=np.float32)
    origin[0], origin[1], origin[2] = o0 + t0, o1 + t1, o2 + t2
    out = np.empty_like(points)
    for k in range(points.shape[0]):
        r0, r1, r2 = _qrotate(q0, q1, q2, q3, points[k, 0], points[k, 1], points[k, 2])
        out[k, 0], out[k, 1], out[k, 2] = r0 + t0, r1 + t1, r2 + t2
    return out, origin


def scan_in_global_frame(scan: ScanNode, *, global_coords=True):
    """(points float32 (N, 3), origin float32 (3,)) as graph2tree inserts ``scan`` (``-g`` or not)."""
    if global_coords:
        return scan.points, scan.translation.astype(np.float32)
    return _transform_scan(scan.points, scan.translation.astype(np.float32), scan.rotation.astype(np.float32))


# ----------------------------------------------------------------------------------------------------
# Ray casting (OcTreeBaseImpl::computeRayKeys, OccupancyOcTreeBase::computeUpdate)
# ----------------------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _key_checked(coordinate, resolution_factor):
    """``coordToKeyChecked`` for one float32 coordinate: (inside, key)."""
    scaled = math.floor(resolution_factor * np.float64(coordinate))
    if scaled >= -32768.0 and scaled < 32768.0:  # also rejects NaN
        return True, np.int64(scaled) + _TREE_MAX_VAL
    return False, np.int64(0)


@numba.njit(cache=True)
def _grow(array, needed):
    """``array`` itself if it holds ``needed`` items, else a copy with at least twice the room."""
    if needed <= array.shape[0]:
        return array
    out = np.empty(max(needed, 2 * array.shape[0]), dtype=array.dtype)
    out[:array.shape[0]] = array
    return out


_DBL_MAX = 1.7976931348623157e308
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing of voxel codes


@numba.njit(cache=True, inline="always")
def _voxel_code(k0, k1, k2):
    return (np.uint64(k0) << np.uint64(32)) | (np.uint64(k1) << np.uint64(16)) | np.uint64(k2)


@numba.njit(cache=True)
def _cast_all(points, scan_offsets, origins, resolution, max_range, capacity):
    """Trace every scan (``computeUpdate``) for at most ``capacity`` voxels.

    Returns (voxel codes (V,) uint64 in first-touch order, event voxel (E,) int32, event hit (E,)
    uint8, ok): events in scan order, one per (scan, voxel); ok False when out of capacity.
    """
    resolution_factor = 1.0 / resolution
    table_size = 1
    while table_size < 2 * capacity:  # load factor <= 1/2
        table_size *= 2
    table_keys = np.zeros(table_size, dtype=np.uint64)
    table_vals = np.zeros(table_size, dtype=np.int32)
    vox_code = np.empty(capacity, dtype=np.uint64)
    last_scan = np.empty(capacity, dtype=np.int32)
    cur_hit = np.empty(capacity, dtype=np.uint8)
    touched = np.empty(capacity, dtype=np.int32)
    counts = np.zeros(2, dtype=np.int64)  # [voxels, voxels touched by the current scan]
    ev_vox = np.empty(1 << 16, dtype=np.int32)
    ev_hit = np.empty(1 << 16, dtype=np.uint8)
    n_ev = 0

    def touch(c0, c1, c2, scan, is_hit):
        """Record that voxel key (c0, c1, c2) is updated by ``scan`` (a hit wins over a miss within a
        scan); voxel indices come from an open-addressing table (code + 1 -> index, 0 = empty).
        Returns False when out of voxel capacity."""
        code = _voxel_code(c0, c1, c2)
        mask = np.uint64(table_size - 1)
        stored = code + np.uint64(1)
        slot = ((code * _GOLDEN) >> np.uint64(20)) & mask
        while table_keys[slot] != stored and table_keys[slot] != 0:
            slot = (slot + np.uint64(1)) & mask
        if table_keys[slot] == 0:
            v = counts[0]
            if v >= capacity:
                return False
            table_keys[slot] = stored
            table_vals[slot] = v
            vox_code[v] = code
            last_scan[v] = -1
            counts[0] = v + 1
        v = table_vals[slot]
        if last_scan[v] != scan:
            last_scan[v] = scan
            cur_hit[v] = 1 if is_hit else 0
            touched[counts[1]] = v
            counts[1] += 1
        elif is_hit:
            cur_hit[v] = 1
        return True

    fr = np.float32(max_range)
    for s in range(origins.shape[0]):
        o0, o1, o2 = origins[s, 0], origins[s, 1], origins[s, 2]
        okx, k0 = _key_checked(o0, resolution_factor)
        oky, k1 = _key_checked(o1, resolution_factor)
        okz, k2 = _key_checked(o2, resolution_factor)
        origin_ok = okx and oky and okz
        counts[1] = 0
        for p in range(scan_offsets[s], scan_offsets[s + 1]):
            px, py, pz = points[p, 0], points[p, 1], points[p, 2]
            d0, d1, d2 = px - o0, py - o1, pz - o2  # float32
            norm = math.sqrt(np.float64(d0 * d0 + d1 * d1 + d2 * d2))
            if max_range < 0.0 or norm <= max_range:
                is_hit = True
                e0, e1, e2 = px, py, pz
            else:  # max-range measurement: free cells up to origin + direction * (float) max_range
                is_hit = False
                if norm > 0.0:
                    fl = np.float32(norm)
                    d0, d1, d2 = d0 / fl, d1 / fl, d2 / fl
                e0, e1, e2 = o0 + d0 * fr, o1 + d1 * fr, o2 + d2 * fr
            okx, j0 = _key_checked(e0, resolution_factor)
            oky, j1 = _key_checked(e1, resolution_factor)
            okz, j2 = _key_checked(e2, resolution_factor)
            end_ok = okx and oky and okz
            if origin_ok and end_ok and not (k0 == j0 and k1 == j1 and k2 == j2):
                # computeRayKeys: the origin's cell, then 3D DDA up to (not including) the end cell
                if not touch(k0, k1, k2, s, False):
                    return vox_code[:0], ev_vox[:0], ev_hit[:0], False
                r0, r1, r2 = e0 - o0, e1 - o1, e2 - o2  # float32
                length = np.float32(math.sqrt(np.float64(r0 * r0 + r1 * r1 + r2 * r2)))
                r0, r1, r2 = r0 / length, r1 / length, r2 / length
                c0, c1, c2 = k0, k1, k2
                step0 = 1 if r0 > 0.0 else (-1 if r0 < 0.0 else 0)
                step1 = 1 if r1 > 0.0 else (-1 if r1 < 0.0 else 0)
                step2 = 1 if r2 > 0.0 else (-1 if r2 < 0.0 else 0)
                tm0 = td0 = tm1 = td1 = tm2 = td2 = _DBL_MAX
                if step0 != 0:
                    border = (np.float64(c0 - _TREE_MAX_VAL) + 0.5) * resolution
                    border += np.float64(np.float32(step0 * resolution * 0.5))
                    tm0 = (border - np.float64(o0)) / np.float64(r0)
                    td0 = resolution / np.float64(abs(r0))
                if step1 != 0:
                    border = (np.float64(c1 - _TREE_MAX_VAL) + 0.5) * resolution
                    border += np.float64(np.float32(step1 * resolution * 0.5))
                    tm1 = (border - np.float64(o1)) / np.float64(r1)
                    td1 = resolution / np.float64(abs(r1))
                if step2 != 0:
                    border = (np.float64(c2 - _TREE_MAX_VAL) + 0.5) * resolution
                    border += np.float64(np.float32(step2 * resolution * 0.5))
                    tm2 = (border - np.float64(o2)) / np.float64(r2)
                    td2 = resolution / np.float64(abs(r2))
                length64 = np.float64(length)
                for _ in range(1 << 22):  # bound only against degenerate input
                    if tm0 < tm1:
                        dim = 0 if tm0 < tm2 else 2
                    else:
                        dim = 1 if tm1 < tm2 else 2
                    if dim == 0:
                        c0 = (c0 + step0) & 0xFFFF  # uint16 key arithmetic
                        tm0 += td0
                    elif dim == 1:
                        c1 = (c1 + step1) & 0xFFFF
                        tm1 += td1
                    else:
                        c2 = (c2 + step2) & 0xFFFF
                        tm2 += td2
                    if c0 == j0 and c1 == j1 and c2 == j2:
                        break
                    if min(min(tm0, tm1), tm2) > length64:
                        break  # passed the end point without reaching its cell (discretisation)
                    if not touch(c0, c1, c2, s, False):
                        return vox_code[:0], ev_vox[:0], ev_hit[:0], False
            if is_hit and end_ok:
                if not touch(j0, j1, j2, s, True):
                    return vox_code[:0], ev_vox[:0], ev_hit[:0], False
        n_touched = counts[1]
        ev_vox = _grow(ev_vox, n_ev + n_touched)
        ev_hit = _grow(ev_hit, n_ev + n_touched)
        for j in range(n_touched):
            v = touched[j]
            ev_vox[n_ev] = v
            ev_hit[n_ev] = cur_hit[v]
            n_ev += 1
    return vox_code[:counts[0]].copy(), ev_vox[:n_ev].copy(), ev_hit[:n_ev].copy(), True


@numba.njit(cache=True)
def _encode_sequences(n_vox, ev_vox, ev_hit, n_words):
    """Per voxel: row of ``n_words`` uint64 holding its updates MSB-first, then its length."""
    rows = np.zeros((n_vox, n_words + 1), dtype=np.uint64)
    for e in range(ev_vox.shape[0]):
        v = ev_vox[e]
        t = rows[v, n_words]
        if ev_hit[e]:
            rows[v, t // 64] |= np.uint64(1) << np.uint64(63 - t % 64)
        rows[v, n_words] = t + np.uint64(1)
    return rows


@numba.njit(cache=True)
def _decode_sequences(rows, n_words, offsets):
    bits = np.empty(offsets[-1], dtype=np.uint8)
    for u in range(rows.shape[0]):
        for t in range(offsets[u + 1] - offsets[u]):
            bits[offsets[u] + t] = (rows[u, t // 64] >> np.uint64(63 - t % 64)) & np.uint64(1)
    return bits


def trace(scans, resolution=0.1, max_range=4.0, *, global_coords=True) -> Trace:
    """Cast the rays of ``scans`` once, as graph2tree inserts them.

    Parameters
    ----------
    scans : sequence of :class:`~octotune.octomap_io.ScanNode` (or of (origin (3,), points (N, 3)))
        In insertion order.
    resolution : float
        Voxel edge in metres (``graph2tree -res``).
    max_range : float
        Metres; rays longer than this are truncated and give no hit; < 0: unlimited (``-m``).
    global_coords : bool
        True: points are global and the pose translation is the origin (``graph2tree -g``); False:
        points are in the scan frame and are transformed by the pose, in float32 as OctoMap does.
    """
    scans = as_scan_nodes(scans)
    if not scans:
        raise InputError("trace: no scans")
    if not (resolution > 0 and math.isfinite(resolution)):
        raise InputError(f"trace: resolution must be positive, got {resolution}")
    if not math.isfinite(max_range):
        raise InputError(f"trace: max_range must be finite, got {max_range}")
    clouds, origins = [], []
    for scan in scans:
        points, origin = scan_in_global_frame(scan, global_coords=global_coords)
        clouds.append(points)
        origins.append(origin)
    points = np.ascontiguousarray(np.concatenate(clouds), dtype=np.float32)
    offsets = np.r_[0, np.cumsum([len(c) for c in clouds])].astype(np.int64)
    origins = np.asarray(origins, dtype=np.float32)
    capacity = 1 << 18
    while True:  # retry with more room: the number of voxels is not known in advance
        codes, ev_vox, ev_hit, ok = _cast_all(points, offsets, origins, float(resolution), float(max_range),
                                              capacity)
        if ok:
            break
        capacity *= 4
    n_words = max(1, -(-len(scans) // 64))
    rows = _encode_sequences(len(codes), ev_vox, ev_hit, n_words)
    # voxels in (x, y, z) order: the code x<<32 | y<<16 | z sorts that way
    order = np.argsort(codes, kind="stable")
    codes, rows = codes[order], rows[order]
    keys = np.stack([(codes >> np.uint64(s)) & np.uint64(0xFFFF) for s in (32, 16, 0)], axis=1).astype(np.uint16)
    # unique sequences in lexicographic order: padded bits word by word, then length
    seq_order = np.lexsort(rows.T[::-1])
    sorted_rows = rows[seq_order]
    new = np.r_[True, np.any(sorted_rows[1:] != sorted_rows[:-1], axis=1)] if len(rows) else np.zeros(0, bool)
    unique_rows = sorted_rows[new]
    sequence_id = np.empty(len(rows), dtype=np.int32)
    sequence_id[seq_order] = np.cumsum(new) - 1
    lengths = unique_rows[:, n_words].astype(np.int64)
    seq_offsets = np.r_[0, np.cumsum(lengths)].astype(np.int64)
    bits = _decode_sequences(unique_rows, n_words, seq_offsets)
    return Trace(float(resolution), float(max_range), bool(global_coords), len(scans), keys, sequence_id,
                 seq_offsets, bits)


# ----------------------------------------------------------------------------------------------------
# Replay
# ----------------------------------------------------------------------------------------------------

def sensor_model_log_odds(p_hit, p_miss, p_min, p_max, *, where="sensor model"):
    """Validate probabilities (scalars or arrays, broadcast to S settings) as graph2tree's checks, and
    return their float32 log-odds (l_hit, l_miss, l_min, l_max), each (S,).

    Every probability must lie in (0, 1), p_miss < p_hit and p_min < p_max; otherwise InputError
    (prefixed by ``where``: the file or option the values came from).
    """
    arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(p, dtype=np.float64)) for p in (p_hit, p_miss, p_min, p_max)))
    p_hit, p_miss, p_min, p_max = (a.reshape(-1) for a in arrays)
    for name, p in (("p_hit", p_hit), ("p_miss", p_miss), ("p_min", p_min), ("p_max", p_max)):
        bad = ~((p > 0.0) & (p < 1.0))
        if bad.any():
            raise InputError(f"{where}: {name} must lie in (0, 1), got {float(p[bad][0])!r}")
    # graph2tree rejects p_miss >= p_hit and p_min >= p_max (its sensor-model checks)
    if np.any(p_miss >= p_hit):
        i = int(np.argmax(p_miss >= p_hit))
        raise InputError(f"{where}: p_miss ({float(p_miss[i])!r}) must be below p_hit ({float(p_hit[i])!r})")
    if np.any(p_min >= p_max):
        i = int(np.argmax(p_min >= p_max))
        raise InputError(f"{where}: p_min ({float(p_min[i])!r}) must be below p_max ({float(p_max[i])!r})")
    return logodds(p_hit), logodds(p_miss), logodds(p_min), logodds(p_max)


@numba.njit(cache=True)
def _common_prefix(offsets, bits):
    """lcp[u] = length of the common prefix of unique sequences u - 1 and u (0 for u = 0)."""
    n = offsets.shape[0] - 1
    lcp = np.zeros(n, dtype=np.int64)
    for u in range(1, n):
        a, b = offsets[u - 1], offsets[u]
        la, lb = offsets[u] - a, offsets[u + 1] - b
        k = 0
        while k < la and k < lb and bits[a + k] == bits[b + k]:
            k += 1
        lcp[u] = k
    return lcp


_BLOCK = 64  # settings per inner vector loop


@numba.njit(cache=True, parallel=True)
def _replay_kernel(offsets, bits, lcp, max_len, l_hit, l_miss, l_min, l_max):
    n_seq = offsets.shape[0] - 1
    n_set = l_hit.shape[0]
    out = np.empty((n_seq, n_set), dtype=np.float32)
    n_blocks = (n_set + _BLOCK - 1) // _BLOCK
    for blk in numba.prange(n_blocks):
        s0 = blk * _BLOCK
        s1 = min(n_set, s0 + _BLOCK)
        width = s1 - s0
        # stack[t] = values after the first t updates of the current sequence (prefix sharing)
        stack = np.zeros((max_len + 1, width), dtype=np.float32)
        hit = l_hit[s0:s1]
        miss = l_miss[s0:s1]
        lo = l_min[s0:s1]
        hi = l_max[s0:s1]
        for u in range(n_seq):
            start = offsets[u]
            length = offsets[u + 1] - start
            for t in range(lcp[u], length):
                upd = hit if bits[start + t] else miss
                prev = stack[t]
                nxt = stack[t + 1]
                for j in range(width):
                    v = prev[j] + upd[j]  # float32 sum, then OctoMap's clamp
                    if v < lo[j]:
                        v = lo[j]
                    elif v > hi[j]:
                        v = hi[j]
                    nxt[j] = v
            out[u, s0:s1] = stack[length]
    return out


def replay_unique(trace: Trace, p_hit, p_miss, p_min, p_max) -> np.ndarray:
    """Final log-odds of every unique update sequence for every setting: float32 (U, S).

    The probabilities are scalars or arrays broadcast to S settings.  Gather per voxel with
    ``values[trace.sequence_id]``.
    """
    l_hit, l_miss, l_min, l_max = sensor_model_log_odds(p_hit, p_miss, p_min, p_max, where="replay")
    lcp = _common_prefix(trace.sequence_offsets, trace.sequence_bits)
    max_len = int(trace.sequence_lengths.max()) if trace.n_sequences else 0
    return _replay_kernel(trace.sequence_offsets, trace.sequence_bits, lcp, max_len,
                          np.ascontiguousarray(l_hit), np.ascontiguousarray(l_miss),
                          np.ascontiguousarray(l_min), np.ascontiguousarray(l_max))


def replay(trace: Trace, p_hit, p_miss, p_min, p_max) -> np.ndarray:
    """Final log-odds of every voxel of ``trace`` for every setting: float32 (V, S), bit-identical to
    the map graph2tree builds with ``-sensor p_miss p_hit -clamping p_min p_max``."""
    return replay_unique(trace, p_hit, p_miss, p_min, p_max)[trace.sequence_id]


def naive_occupancy(trace: Trace) -> np.ndarray:
    """The naive map of section 3.3: bool (V,), True (occupied) once any point fell in the voxel (any
    hit), False (free) if it was only traversed."""
    if trace.n_sequences == 0:
        return np.zeros(0, dtype=bool)
    any_hit = np.maximum.reduceat(trace.sequence_bits, trace.sequence_offsets[:-1]) > 0
    return any_hit[trace.sequence_id]


# ----------------------------------------------------------------------------------------------------
# Storage
# ----------------------------------------------------------------------------------------------------

def save_trace(path, trace: Trace) -> None:
    """Write ``trace`` as a compressed .npz with fixed timestamps (same trace -> same bytes), atomically."""
    arrays = {
        "format_version": np.int64(TRACE_FORMAT_VERSION),
        "resolution": np.float64(trace.resolution),
        "max_range": np.float64(trace.max_range),
        "global_coords": np.bool_(trace.global_coords),
        "n_scans": np.int64(trace.n_scans),
        "keys": np.ascontiguousarray(trace.keys, dtype=np.uint16),
        "sequence_id": np.ascontiguousarray(trace.sequence_id, dtype=np.int32),
        "sequence_offsets": np.ascontiguousarray(trace.sequence_offsets, dtype=np.int64),
        "sequence_bits_packed": np.packbits(trace.sequence_bits.astype(bool)),
    }
    with atomic_path(path, suffix=".npz") as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name, array in arrays.items():
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.asanyarray(array), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, buffer.getvalue())


def load_trace(path) -> Trace:
    """Read a trace written by :func:`save_trace`; a missing, corrupt or foreign file raises InputError."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            if int(data["format_version"]) != TRACE_FORMAT_VERSION:
                raise InputError(f"{path}: trace format version {int(data['format_version'])}, "
                                 f"expected {TRACE_FORMAT_VERSION}")
            offsets = data["sequence_offsets"].astype(np.int64)
            bits = np.unpackbits(data["sequence_bits_packed"], count=int(offsets[-1])).astype(np.uint8)
            trace = Trace(float(data["resolution"]), float(data["max_range"]), bool(data["global_coords"]),
                          int(data["n_scans"]),
                          data["keys"].astype(np.uint16), data["sequence_id"].astype(np.int32), offsets, bits)
    except InputError:
        raise
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"{path}: not a readable trace file: {exc}") from None
    if (trace.keys.ndim != 2 or trace.keys.shape[1] != 3 or len(trace.sequence_id) != len(trace.keys)
            or (len(trace.sequence_id) and (trace.sequence_id.min() < 0
                                            or trace.sequence_id.max() >= trace.n_sequences))
            or np.any(np.diff(offsets) < 1)):
        raise InputError(f"{path}: inconsistent trace arrays")
    return trace
