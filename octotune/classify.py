"""Node classification of an occupancy map against the ground truth (paper section 4.5; DESIGN.md
"Classification"), and the ``octotune eval`` command.

Every voxel known in the map takes part, except those unknown in the ground truth.  A voxel is occupied
when its float32 log-odds is >= ``logodds(p_t)`` (float32), as OctoMap's ``isNodeOccupied``.  Occupied
voxels are visited in ascending key order (x, then y, then z); each checks its own voxel first, then its
26 neighbours ordered by ``(|dx| + |dy| + |dz|, dx, dy, dz)``; the first ground-truth-occupied voxel not
yet associated is associated with it (TP); if there is none, it is a FP.  A free voxel is a TN if the
ground truth is free there and a FN if it is occupied (no neighbourhood).
``TPR = TP / (TP + FN)`` and ``FDR = FP / (TP + FP)``, NaN where the denominator is 0.

The map's voxel set is fixed per cloud set while the settings vary, so :class:`Classifier` does the
geometry once (labels, and each voxel's candidate ground-truth voxels among its 27 in the fixed order)
and :meth:`Classifier.counts` runs only a compiled greedy pass per setting.  Count arrays hold
``[TP, FP, TN, FN]`` in their last axis: (4,) for one map, (S, 4) for S settings, (S, T, 4) for S maps
at T thresholds each.
"""

from __future__ import annotations

import json
import math

import numba
import numpy as np

from .errors import InputError
from .groundtruth import (FREE, OCCUPIED, UNKNOWN, _check, _check_keys, ground_truth_labels,
                          ground_truth_occupied_keys, pack_keys)
from .logodds import logodds

#: The 27 offsets (dx, dy, dz) in the order a voxel queries them: itself first.
NEIGHBOUR_OFFSETS = np.array(sorted(((dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)),
                                    key=lambda d: (abs(d[0]) + abs(d[1]) + abs(d[2]),) + d), dtype=np.int64)
#: Column order of count arrays.
COUNT_NAMES = ("TP", "FP", "TN", "FN")


@numba.njit(cache=True, nogil=True)
def _count_kernel(values, thresholds, no_candidates, greedy, greedy_is_occupied, indptr, candidates, n_truth):
    """[TP, FP, TN, FN] per (map column, threshold): int64 (S, T, 4).

    ``values`` (V, S) and ``thresholds`` (S, T) of one dtype; voxel v is occupied in case (s, t) when
    ``values[v, s] >= thresholds[s, t]``.  ``no_candidates``: known voxels, ground-truth free, with no
    ground-truth-occupied voxel among their 27.  ``greedy`` (R,): the other known voxels in ascending key
    order, ``greedy_is_occupied`` (R,) their ground truth, ``candidates[indptr[r]:indptr[r+1]]`` the ids
    (< n_truth) of the ground-truth-occupied voxels among the 27 of ``greedy[r]``, in query order.
    """
    n_columns, n_thresholds = thresholds.shape
    out = np.zeros((n_columns, n_thresholds, 4), dtype=np.int64)
    # Most voxels have no candidates: count their occupied cases branch-free.  With one threshold per
    # column a flat loop over the columns vectorises (about 5x faster than a nested loop of length 1).
    occupied = np.zeros((n_columns, n_thresholds), dtype=np.int64)
    if n_thresholds == 1:
        flat_thresholds = np.ascontiguousarray(thresholds[:, 0])
        flat_occupied = np.zeros(n_columns, dtype=np.int64)
        for v in no_candidates:
            for s in range(n_columns):
                flat_occupied[s] += values[v, s] >= flat_thresholds[s]
        occupied[:, 0] = flat_occupied
    else:
        for v in no_candidates:
            for s in range(n_columns):
                value = values[v, s]
                for t in range(n_thresholds):
                    occupied[s, t] += value >= thresholds[s, t]
    out[:, :, 1] = occupied
    out[:, :, 2] = no_candidates.shape[0] - occupied
    taken = np.zeros((n_truth, n_columns, n_thresholds), dtype=np.bool_)   # contiguous over cases
    for r in range(greedy.shape[0]):
        v = greedy[r]
        for s in range(n_columns):
            value = values[v, s]
            for t in range(n_thresholds):
                if value >= thresholds[s, t]:
                    associated = False
                    for p in range(indptr[r], indptr[r + 1]):
                        g = candidates[p]
                        if not taken[g, s, t]:
                            taken[g, s, t] = True
                            associated = True
                            break
                    out[s, t, 0 if associated else 1] += 1
                else:
                    out[s, t, 3 if greedy_is_occupied[r] else 2] += 1
    return out


class Classifier:
    """Classifies many occupancy states of one map's voxel set against a data set's ground truth.

    Parameters
    ----------
    keys : (V, 3) uint16 OctoMap keys of the voxels known in the map, unique, any order (the
        association order is the keys' ascending order whatever the order given).
    info : DatasetInfo
    resolution : float, voxel edge in metres (the ground truth grid).
    occupied_keys : optional (G, 3) uint16, a precomputed :func:`ground_truth_occupied_keys` for the same
        ``info`` and ``resolution`` (saves recomputing it for each cloud set of a data set).

    Attributes
    ----------
    labels_ : (V,) int8 ground truth of each map voxel (``FREE``, ``OCCUPIED``, ``UNKNOWN``).
    occupied_keys_ : (G, 3) uint16 ground-truth-occupied voxels (of the whole scene).
    candidate_indptr_, candidate_ids_ : CSR arrays, int64 (V + 1,) and int32: the ids (rows of
        ``occupied_keys_``) of the ground-truth-occupied voxels among the 27 of map voxel v, in query
        order, are ``candidate_ids_[candidate_indptr_[v]:candidate_indptr_[v + 1]]`` (empty for voxels
        unknown in the ground truth).
    """

    def __init__(self, keys, info, resolution=0.1, occupied_keys=None):
        res, _ = _check(info, resolution)
        keys = _check_keys(keys)
        codes = pack_keys(keys)
        order = np.argsort(codes, kind="stable")
        sorted_codes = codes[order]
        if np.any(sorted_codes[1:] == sorted_codes[:-1]):
            dup = keys[order[np.flatnonzero(sorted_codes[1:] == sorted_codes[:-1])[0]]]
            raise InputError(f"map keys must be unique; key {tuple(int(k) for k in dup)} appears twice")
        if occupied_keys is None:
            occupied_keys = ground_truth_occupied_keys(info, res)
        self.occupied_keys_ = _check_keys(occupied_keys, "occupied_keys").astype(np.uint16)
        self.labels_ = ground_truth_labels(keys, info, res, occupied_keys=self.occupied_keys_)
        self.n_voxels = len(keys)

        # Invert the neighbourhood: ground-truth voxel g is candidate number o of map voxel g - offset[o].
        # This touches 27 G keys instead of 27 V, G being a thin shell around the boxes.
        truth = self.occupied_keys_.astype(np.int64)
        voxel, rank, truth_id = [], [], []
        for o, offset in enumerate(NEIGHBOUR_OFFSETS):
            neighbour = truth - offset
            valid = np.all((neighbour >= 0) & (neighbour <= 65535), axis=1)
            neighbour_codes = pack_keys(neighbour[valid])
            pos = np.searchsorted(sorted_codes, neighbour_codes)
            found = pos < len(sorted_codes)
            found[found] = sorted_codes[pos[found]] == neighbour_codes[found]
            voxel.append(pos[found])                        # position in ascending key order
            rank.append(np.full(int(found.sum()), o))
            truth_id.append(np.flatnonzero(valid)[found])
        voxel, rank, truth_id = (np.concatenate(a).astype(np.int64) for a in (voxel, rank, truth_id))
        keep = self.labels_[order[voxel]] != UNKNOWN
        voxel, rank, truth_id = voxel[keep], rank[keep], truth_id[keep]
        by_voxel_then_rank = np.lexsort((rank, voxel))
        voxel, truth_id = voxel[by_voxel_then_rank], truth_id[by_voxel_then_rank]

        # Greedy pass inputs, in ascending key order.
        greedy_pos, starts, lengths = np.unique(voxel, return_index=True, return_counts=True)
        self._greedy = order[greedy_pos].astype(np.int64)
        self._greedy_is_occupied = self.labels_[self._greedy] == OCCUPIED
        self._indptr = np.append(starts, len(voxel)).astype(np.int64)
        self._candidates = truth_id.astype(np.int32)
        has_candidates = np.zeros(len(keys), dtype=bool)
        has_candidates[self._greedy] = True
        self._no_candidates = np.flatnonzero(~has_candidates & (self.labels_ == FREE)).astype(np.int64)

        lengths_per_voxel = np.zeros(len(keys), dtype=np.int64)
        lengths_per_voxel[self._greedy] = lengths
        self.candidate_indptr_ = np.concatenate([[0], np.cumsum(lengths_per_voxel)])
        self.candidate_ids_ = self._candidates[np.argsort(order[voxel], kind="stable")]

    def _run(self, values, thresholds):
        if values.shape[0] != self.n_voxels:
            raise InputError(f"expected {self.n_voxels} voxels (one per map key), got {values.shape[0]}")
        return _count_kernel(np.ascontiguousarray(values), np.ascontiguousarray(thresholds), self._no_candidates,
                             self._greedy, self._greedy_is_occupied, self._indptr, self._candidates,
                             len(self.occupied_keys_))

    def counts(self, occupied) -> np.ndarray:
        """[TP, FP, TN, FN] of occupancy masks: bool (V,) -> int64 (4,); bool (V, S) -> int64 (S, 4)."""
        occupied = np.asarray(occupied, dtype=bool)
        if occupied.ndim not in (1, 2):
            raise InputError(f"occupied must have shape (V,) or (V, S), got {occupied.shape}")
        columns = occupied.reshape(len(occupied), -1).view(np.uint8)
        out = self._run(columns, np.ones((columns.shape[1], 1), dtype=np.uint8))
        return out.reshape(occupied.shape[1:] + (4,))

    def counts_from_log_odds(self, log_odds, p_t) -> np.ndarray:
        """[TP, FP, TN, FN] of maps given by log-odds and occupancy thresholds.

        ``log_odds``: (V,) one map or (V, S) S maps, float32 as stored by OctoMap (other dtypes are cast
        to float32).  ``p_t``: occupancy probability thresholds in (0, 1), compared in float32 as
        ``logodds(p_t)``:

        ==============  ==============  =========================================
        log_odds        p_t             result, int64
        ==============  ==============  =========================================
        (V,)            scalar / (T,)   (4,) / (T, 4)
        (V, S)          scalar / (S,)   (S, 4): map s at threshold p_t[s]
        (V, S)          (S, T)          (S, T, 4): map s at each of its T thresholds
        ==============  ==============  =========================================

        The (S, T) form evaluates e.g. the 9 AUC thresholds of each setting without copying the maps.
        """
        log_odds = np.asarray(log_odds, dtype=np.float32)
        p_t = np.asarray(p_t, dtype=np.float64)
        if not np.all((p_t > 0) & (p_t < 1)):
            raise InputError(f"occupancy threshold p_t must lie in (0, 1), got {p_t.tolist()!r}")
        if log_odds.ndim == 1 and p_t.ndim <= 1:
            columns, thresholds, shape = log_odds[:, None], logodds(p_t).reshape(1, -1), p_t.shape + (4,)
        elif log_odds.ndim == 2 and (p_t.ndim == 0 or p_t.shape in ((log_odds.shape[1],),
                                                                     (log_odds.shape[1], p_t.shape[-1]))):
            thresholds = np.broadcast_to(logodds(p_t).reshape(p_t.shape[:1] + (-1,)),
                                         (log_odds.shape[1], p_t.shape[1] if p_t.ndim == 2 else 1))
            columns = log_odds
            shape = (log_odds.shape[1],) + p_t.shape[1:] + (4,)
        else:
            raise InputError(f"log_odds {log_odds.shape} and p_t {p_t.shape} do not match: expected (V,) with "
                             "a scalar or (T,), or (V, S) with a scalar, (S,) or (S, T)")
        return self._run(columns, thresholds).reshape(shape)


def rates(counts):
    """``(TPR, FDR)`` float64 arrays of counts (..., 4) [TP, FP, TN, FN]; NaN where undefined."""
    counts = np.asarray(counts, dtype=np.float64)
    tp, fp, fn = counts[..., 0], counts[..., 1], counts[..., 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        tpr = np.where(tp + fn > 0, tp / (tp + fn), np.nan)
        fdr = np.where(tp + fp > 0, fp / (tp + fp), np.nan)
    return tpr, fdr


def classify_map(keys, log_odds, info, resolution, p_t) -> dict:
    """Classify one map: keys (V, 3) uint16, log_odds (V,) float32, threshold ``p_t`` in (0, 1).

    Returns ``{"TP", "FP", "TN", "FN"}`` (int) and ``{"TPR", "FDR"}`` (float, NaN if undefined).
    """
    counts = Classifier(keys, info, resolution).counts_from_log_odds(np.asarray(log_odds).reshape(-1), float(p_t))
    tpr, fdr = rates(counts)
    out = {name: int(c) for name, c in zip(COUNT_NAMES, counts)}
    out.update(TPR=float(tpr), FDR=float(fdr))
    return out


# ----------------------------------------------------------------------------------------------- CLI

def add_arguments(parser):
    parser.add_argument("map", metavar="MAP.ot", help="OctoMap full-probability map (.ot)")
    parser.add_argument("--dataset", required=True, metavar="DATASET_DIR",
                        help="data set directory (or its dataset.yaml) giving the boxes and the ground plane")
    parser.add_argument("--threshold", required=True, type=float, metavar="PT",
                        help="occupancy probability threshold p_t in (0, 1)")
    parser.add_argument("--resolution", type=float, default=0.1, metavar="R",
                        help="ground truth voxel edge in metres; must equal the map's (default 0.1)")
    parser.add_argument("--json", action="store_true", help="print one JSON object (NaN as null)")


def run(args) -> int:
    from .dataset import load_dataset
    from .octomap_io import read_ot      # lazily: only this command needs the .ot reader

    if not 0.0 < args.threshold < 1.0:
        raise InputError(f"--threshold must lie in (0, 1), got {args.threshold!r}")
    if not args.resolution > 0:
        raise InputError(f"--resolution must be positive, got {args.resolution!r}")
    info = load_dataset(args.dataset)
    tree = read_ot(args.map)
    if not math.isclose(float(tree.resolution), args.resolution, rel_tol=1e-9, abs_tol=0.0):
        raise InputError(f"{args.map}: map resolution {tree.resolution:g} m differs from the ground truth "
                         f"grid's {args.resolution:g} m (--resolution)")
    result = classify_map(tree.keys, tree.log_odds, info, args.resolution, args.threshold)
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in result.items()}))
    else:
        for name, value in result.items():
            print(f"{name}\t{value}")
    return 0
