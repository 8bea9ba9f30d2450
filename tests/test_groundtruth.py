"""Ground truth on hand-made scenes (DESIGN.md "Ground truth").

Voxel i spans [i, i+1] in voxel units (0.1 m), key = i + 32768.  World y points down; the ground normal
is (0, -1, 0), so a box's bottom face is its +y face.
"""

import itertools

import numpy as np
import pytest
from scipy.spatial import cKDTree

from octotune.dataset import ZED_HD720, Box, Camera, DatasetInfo, Ground
from octotune.errors import InputError
from octotune.groundtruth import (FREE, OCCUPIED, UNKNOWN, ground_truth_labels, ground_truth_occupied_keys,
                                  pack_keys)

RES = 0.1
K0 = 32768


def scene(boxes, ground_y=10.0, normal=(0.0, -1.0, 0.0)):
    """A data set whose ground plane is y = ground_y metres (y down)."""
    return DatasetInfo("test", "", "", "", Camera(**ZED_HD720), Ground(np.array(normal), ground_y),
                       tuple(boxes))


def box_m(lo, hi, rotation=np.eye(3)):
    """An axis-aligned box given by its corners in voxel units, converted to metres."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    return Box((lo + hi) / 2 * RES, (hi - lo) * RES, np.asarray(rotation, float))


def keys_of(indices):
    return np.asarray(indices, dtype=np.int64) + K0


def as_set(keys):
    return {tuple(int(v) - K0 for v in k) for k in keys}


def shell_by_intervals(lo, hi):
    """Voxels meeting a face of the axis-aligned box [lo, hi] other than its +y face, by interval logic:
    the closed cube [i, i+1] meets the plane x = c iff i <= c <= i + 1, and an interval [a, b] iff
    i <= b and i + 1 >= a."""
    def meets_value(i, c):
        return i <= c <= i + 1

    def meets_interval(i, a, b):
        return i <= b and i + 1 >= a

    ranges = [range(int(np.floor(l)) - 1, int(np.ceil(h)) + 1) for l, h in zip(lo, hi)]
    out = set()
    for v in itertools.product(*ranges):
        for axis, side in itertools.product(range(3), (0, 1)):
            if axis == 1 and side == 1:
                continue                                   # bottom face
            c = (lo, hi)[side][axis]
            others = [a for a in range(3) if a != axis]
            if meets_value(v[axis], c) and all(meets_interval(v[a], lo[a], hi[a]) for a in others):
                out.add(v)
    return out


def test_grid_aligned_box_shell_count_and_place():
    # Box [0,4] x [2,6] x [0,4] voxels, floating (ground at y = 100 voxels).  Closed cubes meeting the
    # closed box: i in -1..4, j in 1..6, k in -1..4 -> 216; not touching its surface: 2x2x2 -> 208 touch
    # it.  Touching only the bottom face y = 6: i, k in 1..2, j in {5, 6} -> 8.  So 200 shell voxels.
    lo, hi = (0, 2, 0), (4, 6, 4)
    occupied = ground_truth_occupied_keys(scene([box_m(lo, hi)]), RES)
    assert len(occupied) == 200
    assert as_set(occupied) == shell_by_intervals(lo, hi)
    # Faces on voxel boundaries make the shell two voxels thick: both neighbours of the plane x = 0.
    assert {(-1, 3, 2), (0, 3, 2)} <= as_set(occupied)
    assert (1, 3, 2) not in as_set(occupied)


def test_box_offset_by_a_fraction_of_a_voxel():
    # [0.25, 4.25] x [2.3, 6.3] x [0.4, 4.4]: every face inside a voxel layer.  Meeting the box: 5^3 =
    # 125, interior 3^3 = 27 -> 98 on the surface; only-bottom (j = 6, i and k in 1..3): 9 -> 89.
    lo, hi = (0.25, 2.3, 0.4), (4.25, 6.3, 4.4)
    occupied = ground_truth_occupied_keys(scene([box_m(lo, hi)]), RES)
    assert len(occupied) == 89
    assert as_set(occupied) == shell_by_intervals(lo, hi)
    assert (0, 2, 0) in as_set(occupied) and (0, 6, 0) in as_set(occupied)


def test_keys_sorted_ascending_and_uint16():
    occupied = ground_truth_occupied_keys(scene([box_m((0, 2, 0), (4, 6, 4)), box_m((-9, 0, -3), (-7, 2, 5))]), RES)
    assert occupied.dtype == np.uint16 and occupied.shape[1] == 3
    codes = pack_keys(occupied)
    assert np.all(np.diff(codes) > 0)
    assert np.array_equal(occupied[np.lexsort(occupied.T[::-1])], occupied)


def test_labels_interior_bottom_ground_and_free():
    # The box [0,4] x [2,6] x [0,4] stands on the ground y = 6 voxels (0.6 m).
    info = scene([box_m((0, 2, 0), (4, 6, 4))], ground_y=0.6)
    cases = {
        (1, 3, 1): UNKNOWN,     # inside, touching nothing
        (1, 5, 1): UNKNOWN,     # inside, touching only the bottom face; its centre is 0.5 above ground
        (1, 1, 1): OCCUPIED,    # just above the top face (closed cube touches it)
        (-1, 5, 1): OCCUPIED,   # beside a side face, lowest known layer
        (-1, 6, 1): UNKNOWN,    # beside a side face but on the ground layer
        (1, 6, 1): UNKNOWN,     # below the bottom face: ground
        (-2, 5, 1): FREE,       # outside, not touching
        (8, 0, 8): FREE,
        (8, 40, 8): UNKNOWN,    # under ground
    }
    labels = ground_truth_labels(keys_of(list(cases)), info, RES)
    assert labels.dtype == np.int8
    assert labels.tolist() == list(cases.values())
    occupied = as_set(ground_truth_occupied_keys(info, RES))
    assert all(j <= 5 for _, j, _ in occupied)


def test_ground_rule_half_voxel_boundary():
    # Ground y = 1.0 m = 10 voxels: voxel j = 9 (centre 0.5 voxel above) is known, j = 10 is not;
    # offsets such as 0.3 m that are not exact binary fractions still sit on the voxel boundary.
    for ground_y, first_unknown in ((1.0, 10), (0.3, 3), (0.7, 7), (0.31, 3), (0.29, 2)):
        info = scene([box_m((50, -20, 50), (52, -18, 52))], ground_y=ground_y)
        labels = ground_truth_labels(keys_of([(0, first_unknown - 1, 0), (0, first_unknown, 0)]), info, RES)
        assert labels.tolist() == [FREE, UNKNOWN], ground_y


def test_ground_tilted_normal():
    # Ground plane through the origin tilted 45 degrees about z: n = (1, -1, 0) / sqrt 2.
    n = np.array([1.0, -1.0, 0.0]) / np.sqrt(2)
    info = scene([box_m((50, -80, 50), (52, -78, 52))], ground_y=0.0, normal=n)
    idx = np.array([(i, j, 0) for i in range(-3, 4) for j in range(-3, 4)])
    labels = ground_truth_labels(keys_of(idx), info, RES)
    height = ((idx + 0.5) @ n)
    assert np.array_equal(labels == UNKNOWN, height < 0.5 - 1e-9)
    assert 0 < (labels == UNKNOWN).sum() < len(idx)


def rotation_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def sampled_faces(box, spacing):
    """Points on a box's five non-bottom faces (the +y face in box axes is the bottom here), voxel units."""
    half = box.size / 2 / RES
    pts = []
    for axis, sign in itertools.product(range(3), (-1, 1)):
        if axis == 1 and sign == 1 and box.rotation[1, 1] > 0.9:
            continue
        p, q = [a for a in range(3) if a != axis]
        s = np.arange(-half[p], half[p] + spacing / 2, spacing)
        t = np.arange(-half[q], half[q] + spacing / 2, spacing)
        local = np.zeros((len(s) * len(t), 3))
        local[:, axis] = sign * half[axis]
        local[:, p], local[:, q] = np.repeat(s, len(t)), np.tile(t, len(s))
        pts.append(local @ box.rotation.T + box.center / RES)
    return np.concatenate(pts)


@pytest.mark.parametrize("rotation", [rotation_y(np.pi / 4),
                                      rotation_y(0.3) @ np.array([[1, 0, 0], [0, np.cos(0.2), -np.sin(0.2)],
                                                                  [0, np.sin(0.2), np.cos(0.2)]])])
def test_rotated_box_matches_dense_face_sampling(rotation):
    box = Box(np.array([0.237, 0.413, 0.271]), np.array([0.8, 0.4, 0.5]), rotation)
    occupied = ground_truth_occupied_keys(scene([box]), RES).astype(np.int64) - K0
    spacing = 0.02                                              # voxels
    pts = sampled_faces(box, spacing)
    # Every sampled face point lies in an occupied voxel ...
    sampled = {tuple(v) for v in np.floor(pts).astype(np.int64)}
    assert sampled <= {tuple(v) for v in occupied}
    # ... and every occupied cube, grown by the sampling gap, holds a sample (it really meets a face).
    gap, _ = cKDTree(pts).query(occupied + 0.5, p=np.inf)
    assert np.all(gap <= 0.5 + spacing)
    # Not a trivial pass: the cubes' neighbours that are not occupied are mostly clear of the faces.
    assert len(occupied) > len(sampled) * 0.9


def test_rotated_box_bottom_face_excluded():
    # 45 degree yaw keeps +y as the bottom: voxels right under the box's centre touch only the bottom.
    box = Box(np.array([0.25, 0.45, 0.25]), np.array([0.8, 0.4, 0.8]), rotation_y(np.pi / 4))
    occupied = as_set(ground_truth_occupied_keys(scene([box]), RES))
    assert (2, 6, 2) not in occupied                           # y 0.6..0.7 meets the bottom y = 0.65 only
    assert (2, 2, 2) in occupied                               # meets the top face y = 0.25
    labels = ground_truth_labels(keys_of([(2, 6, 2), (2, 5, 2), (2, 4, 2)]), scene([box]), RES)
    assert labels.tolist() == [UNKNOWN, UNKNOWN, UNKNOWN]      # centres 0.65 (on), 0.55, 0.45: inside
    labels = ground_truth_labels(keys_of([(2, 7, 2)]), scene([box]), RES)
    assert labels.tolist() == [FREE]


def test_bottom_face_follows_the_ground_normal():
    # With the ground normal along +y (y up), the -y face is the bottom instead.
    lo, hi = (0, 2, 0), (4, 6, 4)
    info = scene([box_m(lo, hi)], ground_y=100.0, normal=(0.0, 1.0, 0.0))
    occupied = as_set(ground_truth_occupied_keys(info, RES))
    assert (1, 1, 1) not in occupied and (1, 6, 1) in occupied


def test_bad_input_raises():
    good = box_m((0, 2, 0), (4, 6, 4))
    with pytest.raises(InputError, match="resolution"):
        ground_truth_occupied_keys(scene([good]), 0.0)
    with pytest.raises(InputError, match="boxes"):
        ground_truth_occupied_keys(scene([]), RES)
    with pytest.raises(InputError, match=r"boxes\[1\].size"):
        ground_truth_occupied_keys(scene([good, Box(np.zeros(3), np.array([0.1, 0.0, 0.1]), np.eye(3))]), RES)
    with pytest.raises(InputError, match="rotation"):
        ground_truth_labels(keys_of([(0, 0, 0)]), scene([Box(np.zeros(3), np.ones(3), 2 * np.eye(3))]), RES)
    with pytest.raises(InputError, match="key range"):
        ground_truth_occupied_keys(scene([Box(np.array([4000.0, 0, 0]), np.ones(3), np.eye(3))]), RES)
    with pytest.raises(InputError, match=r"\(V, 3\)"):
        ground_truth_labels(np.zeros((4, 2), np.uint16), scene([good]), RES)
