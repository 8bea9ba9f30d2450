"""Analytic ground truth of a data set on the map's voxel grid (DESIGN.md "Ground truth").

Voxels are OctoMap keys: ``uint16`` per axis, voxel ``k`` spans ``[(k - 32768) res, (k - 32767) res]``
along its axis, with its centre at ``(k - 32768 + 0.5) res``.  A voxel's label is decided in this order:

1. ``UNKNOWN`` if its centre ``c`` lies below the ground plane or less than half a voxel above it
   (``n . c + offset < res / 2``): the ground is not part of the evaluation;
2. ``OCCUPIED`` if its closed cube meets a face of a box other than the box's bottom face (the face
   whose outward normal is most aligned with ``-n``; the first such face in the order -x, +x, -y, +y,
   -z, +z of the box's own axes on a tie); the test is exact (separating axis theorem between the
   rectangle and the cube), so boxes may be rotated about any axis;
3. ``UNKNOWN`` if its centre lies inside a box (closed): the inside of a box cannot be observed;
4. ``FREE`` otherwise.

All geometry is computed in voxel units (metres / res).  Comparisons allow ``EPS`` = 1e-9 voxel, so that
a face or ground plane given in decimal metres that lies on a voxel boundary counts as touching it, as
exact arithmetic would have it, whatever the rounding of ``0.3 / 0.1``.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

#: Label codes (int8).
FREE, OCCUPIED, UNKNOWN = 0, 1, -1
#: OctoMap's key of the voxel whose lower corner is the origin.
KEY_ORIGIN = 32768
#: Geometric tolerance, in voxels (see the module docstring).
EPS = 1e-9


def pack_keys(keys) -> np.ndarray:
    """int64 codes ``x << 32 | y << 16 | z`` of keys (..., 3); ascending codes = ascending (x, y, z)."""
    k = np.asarray(keys).astype(np.int64)
    return (k[..., 0] << 32) | (k[..., 1] << 16) | k[..., 2]


def unpack_keys(codes) -> np.ndarray:
    """Inverse of :func:`pack_keys`: uint16 keys (..., 3)."""
    c = np.asarray(codes, dtype=np.int64)
    return np.stack([(c >> 32) & 0xFFFF, (c >> 16) & 0xFFFF, c & 0xFFFF], axis=-1).astype(np.uint16)


def _dot(points, vector):
    """``points @ vector`` for points (N, 3) and a 3-vector, as plain products: numpy's matmul with an
    inner dimension of 3 is many times slower than this on large N."""
    return points[:, 0] * vector[0] + points[:, 1] * vector[1] + points[:, 2] * vector[2]


def _check(info, resolution):
    """Validate what the ground truth needs; ``info`` may not come from a checked dataset.yaml."""
    name = getattr(info, "name", "dataset")
    try:
        res = float(resolution)
    except (TypeError, ValueError):
        raise InputError(f"resolution must be a number, got {resolution!r}") from None
    if not (np.isfinite(res) and res > 0):
        raise InputError(f"resolution must be positive, got {resolution!r}")
    if not info.boxes:
        raise InputError(f"{name}: 'boxes' is empty: the ground truth needs at least one box")
    normal = np.asarray(info.ground.normal, dtype=float)
    if normal.shape != (3,) or not abs(np.linalg.norm(normal) - 1.0) < 1e-6:
        raise InputError(f"{name}: 'ground.normal' must be a unit 3-vector, got {info.ground.normal!r}")
    if not np.isfinite(float(info.ground.offset)):
        raise InputError(f"{name}: 'ground.offset' must be finite, got {info.ground.offset!r}")
    for i, box in enumerate(info.boxes):
        size = np.asarray(box.size, dtype=float)
        center = np.asarray(box.center, dtype=float)
        rot = np.asarray(box.rotation, dtype=float)
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise InputError(f"{name}: 'boxes[{i}].size' must be 3 positive numbers, got {box.size!r}")
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise InputError(f"{name}: 'boxes[{i}].center' must be 3 finite numbers, got {box.center!r}")
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) \
                or np.linalg.det(rot) < 0:
            raise InputError(f"{name}: 'boxes[{i}].rotation' must be a 3x3 rotation matrix")
    return res, name


def _faces(box, ground_normal, res):
    """The box's faces other than the bottom one, in voxel units.

    Returns ``centres`` (F, 3), ``half_u`` (F, 3), ``half_v`` (F, 3), ``normals`` (F, 3), F = 5: each
    face is ``centre + s half_u + t half_v`` for ``s, t`` in [-1, 1], with unit outward ``normal``.
    """
    rot = np.asarray(box.rotation, dtype=float)
    centre = np.asarray(box.center, dtype=float) / res
    half = np.asarray(box.size, dtype=float) / (2.0 * res)
    faces = []
    for axis in range(3):
        p, q = [a for a in range(3) if a != axis]
        for sign in (-1.0, 1.0):
            faces.append((centre + sign * half[axis] * rot[:, axis], half[p] * rot[:, p], half[q] * rot[:, q],
                          sign * rot[:, axis]))
    alignment = [float(np.dot(f[3], -ground_normal)) for f in faces]
    del faces[int(np.argmax(alignment))]
    return tuple(np.array(x) for x in zip(*faces))


def _cubes_meet_face(cubes, centre, half_u, half_v, normal):
    """Whether each closed unit cube ``[i, i+1]^3`` (lower corners ``cubes`` (N, 3)) meets the face.

    Separating axis test between a convex planar polygon and an axis-aligned box: the candidate axes are
    the cube's face normals, the polygon's normal and the cross products of the polygon's edge directions
    with the cube's edge directions (the facet normals of their Minkowski difference).  Returns bool (N,).
    """
    delta = centre - (cubes + 0.5)                                        # (N, 3)
    axes = [np.eye(3)[k] for k in range(3)] + [normal]
    for edge in (half_u, half_v):
        for k in range(3):
            axis = np.cross(np.eye(3)[k], edge)
            length = np.linalg.norm(axis)
            if length > 1e-12 * np.linalg.norm(edge):                     # parallel edges: no new axis
                axes.append(axis / length)
    meets = np.ones(len(cubes), dtype=bool)
    for axis in axes:
        reach = abs(axis @ half_u) + abs(axis @ half_v) + 0.5 * np.abs(axis).sum()
        meets &= np.abs(_dot(delta, axis)) <= reach + EPS
    return meets


def _height(centres, ground, res):
    """Height of voxel centres (N, 3) (voxel units) above the ground plane, in voxels."""
    return _dot(centres, np.asarray(ground.normal, dtype=float)) + float(ground.offset) / res


def ground_truth_occupied_keys(info, resolution=0.1) -> np.ndarray:
    """Keys of all ground-truth-occupied voxels of ``info``'s boxes, uint16 (G, 3), ascending (x, y, z).

    ``info`` is a :class:`octotune.dataset.DatasetInfo`; ``resolution`` is the voxel edge in metres.
    Raises :class:`InputError` on a resolution that is not positive, no boxes, a box that is not a
    positive-size rotated cuboid, or a box beyond OctoMap's key range at this resolution.
    """
    res, name = _check(info, resolution)
    normal = np.asarray(info.ground.normal, dtype=float)
    codes = []
    for b, box in enumerate(info.boxes):
        for centre, half_u, half_v, face_normal in zip(*_faces(box, normal, res)):
            extent = np.abs(half_u) + np.abs(half_v)
            lo = np.ceil(centre - extent - 1.0 - EPS).astype(np.int64)    # cubes [i, i+1] meeting the
            hi = np.floor(centre + extent + EPS).astype(np.int64)         # face's bounding box
            if np.any(lo + KEY_ORIGIN < 0) or np.any(hi + KEY_ORIGIN > 65535):
                raise InputError(f"{name}: 'boxes[{b}]' lies beyond OctoMap's key range at resolution {res:g} m")
            grid = np.stack(np.meshgrid(*[np.arange(l, h + 1) for l, h in zip(lo, hi)], indexing="ij"),
                            axis=-1).reshape(-1, 3)
            grid = grid[_cubes_meet_face(grid.astype(float), centre, half_u, half_v, face_normal)]
            grid = grid[_height(grid + 0.5, info.ground, res) >= 0.5 - EPS]
            codes.append(pack_keys(grid + KEY_ORIGIN))
    return unpack_keys(np.unique(np.concatenate(codes)))


def _check_keys(keys, what="keys"):
    keys = np.asarray(keys)
    if keys.ndim != 2 or keys.shape[1] != 3:
        raise InputError(f"{what} must have shape (V, 3), got {keys.shape}")
    if keys.size and (not np.issubdtype(keys.dtype, np.integer) or keys.min() < 0 or keys.max() > 65535):
        raise InputError(f"{what} must be OctoMap keys (integers in 0..65535)")
    return keys


def ground_truth_labels(keys, info, resolution=0.1, occupied_keys=None) -> np.ndarray:
    """Ground-truth label of each voxel: int8 (V,) of ``FREE``, ``OCCUPIED``, ``UNKNOWN``.

    ``keys`` (V, 3) uint16 OctoMap keys, any order; ``resolution`` in metres.  ``occupied_keys`` may pass
    a precomputed :func:`ground_truth_occupied_keys` result (G, 3) for the same ``info`` and resolution.
    """
    res, _ = _check(info, resolution)
    keys = _check_keys(keys)
    if occupied_keys is None:
        occupied_keys = ground_truth_occupied_keys(info, res)
    centres = keys.astype(np.int64) - KEY_ORIGIN + 0.5                     # voxel units
    labels = np.full(len(keys), FREE, dtype=np.int8)
    for box in info.boxes:
        offset = centres - np.asarray(box.center, dtype=float) / res
        rotation = np.asarray(box.rotation, dtype=float)
        half = np.asarray(box.size, dtype=float) / (2.0 * res)
        inside = np.ones(len(keys), dtype=bool)
        for axis in range(3):                                               # box frame coordinates
            inside &= np.abs(_dot(offset, rotation[:, axis])) <= half[axis] + EPS
        labels[inside] = UNKNOWN
    labels[np.isin(pack_keys(keys), pack_keys(occupied_keys))] = OCCUPIED
    labels[_height(centres, info.ground, res) < 0.5 - EPS] = UNKNOWN
    return labels
