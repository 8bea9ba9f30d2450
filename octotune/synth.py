"""Synthetic stereo data sets: two boxes in a tetromino layout, filmed by a ZED orbiting them twice.

The scene follows section 4 of the paper: two cuboid boxes laid out as one of the five free tetrominoes
(I, O, S: two 2-cell boxes; L, T: a 3-cell and a 1-cell box), the layout's bottom-face centroid at the
centre of a circle of radius 2.96 m, in front of buildings (brick facades with windows 8-12 m from the
centre, paved ground) or in a parking lot (asphalt with bay markings, parked cars 8 m or more from the
centre, sky).  The boxes carry Voronoi posters (random-colour polygons of about 3 x 3 cm, defined in
face coordinates, so every frame sees the same print) or plain cardboard.

Images are ray cast (numba, image rows in parallel; every pixel is computed independently, so the
result does not depend on the thread count) with Lambertian shading (sun with hard shadows + ambient),
2 x 2 supersampling, vignetting, a slight left/right exposure difference and Gaussian sensor noise, then
written as 8-bit colour PNG.

Frames
------
``scene``     rendering frame: origin = circle centre on the ground, x east, y north, z up (metres).
``world``     the data set's frame = the first keyframe's (= first frame's) TRUE camera frame:
              x right, y down, z forward (ORB-SLAM's).  ``dataset.yaml`` and both trajectories use it.
``camera``    x right, y down, z forward; ``T_sc`` maps camera to scene coordinates.

Output layout (DESIGN.md): ``dataset.yaml``, ``left/<t_ns>.png``, ``right/<t_ns>.png``,
``KeyFrameTrajectory.txt`` (simulated ORB-SLAM2 keyframes with drift and jitter) and
``groundtruth.txt`` (true pose of every frame).
"""

from __future__ import annotations

import argparse
import functools
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit, prange

from .dataset import Box, Camera, DatasetInfo, Ground, ZED_HD720, dump_dataset
from .errors import InputError
from .fileio import atomic_dir
from .trajectory import format_tum, pose_matrix

ENVIRONMENTS = ("building", "parking")
TEXTURES = ("voronoi", "plain")
#: Boxes of each free tetromino as (x0, y0, nx, ny) in cells: two boxes per layout.
LAYOUTS = {
    "I": ((0, 0, 2, 1), (2, 0, 2, 1)),
    "O": ((0, 0, 2, 1), (0, 1, 2, 1)),
    "S": ((0, 0, 2, 1), (1, 1, 2, 1)),
    "L": ((0, 0, 3, 1), (2, 1, 1, 1)),
    "T": ((0, 0, 3, 1), (1, 1, 1, 1)),
}

#: Object ids of :func:`render_pair`'s id map.  Target box ``i`` is ``BOX_ID + i``; facade ``k`` of the
#: building environment is ``FACADE_ID + k``; part ``j`` of the parked cars is ``CAR_ID + j``.
SKY_ID, GROUND_ID, BOX_ID, FACADE_ID, CAR_ID = 0, 1, 2, 100, 200

FRAME_INTERVAL_NS = 66_666_667  # 15 frames per second (ZED HD720 runs at 15-60 fps)
VORONOI_CELL = 0.03             # metres: mean polygon of the paper's posters is about 3 x 3 cm
CLEAR_RADIUS = 8.0              # metres: no facade or car comes closer to the circle centre

# Materials of cuboids (_MAT_*) and of the ground (_GROUND_*); hit kinds of the tracer (_HIT_*).
_MAT_PLAIN, _MAT_VORONOI, _MAT_PAINT, _MAT_GLASS, _MAT_TYRE = 0, 1, 2, 3, 4
_GROUND_PAVING, _GROUND_ASPHALT = 0, 1
_HIT_SKY, _HIT_GROUND, _HIT_CUBOID, _HIT_FACADE = 0, 1, 2, 3


@dataclass(frozen=True)
class Scene:
    """Everything the ray caster needs, in the scene frame (z up, metres).

    Cuboids: the ``n_targets`` target boxes first, then environment cuboids (car parts).

    Attributes
    ----------
    cuboid_center, cuboid_half : float64 (N, 3) centre and half edge lengths (box axes).
    cuboid_rotation : float64 (N, 3, 3) scene_from_box rotations.
    cuboid_material : int64 (N,) ``_MAT_*`` code.
    cuboid_color : float64 (N, 3) linear RGB albedo (paint colour; unused by posters).
    cuboid_seed : int64 (N,) seed of the cuboid's texture (its Voronoi posters).
    cuboid_object : int64 (N,) object id written to the id map.
    n_targets : int, number of target boxes.
    ground_material : int, ``_GROUND_*`` code; ``lot`` float64 (6,): cos and sin of the lot/paving
        axis, the two bay row offsets (m, signed), bay width and depth (m).
    facade_normal : float64 (M, 2) outward unit normals; ``facade_distance`` (M,) m from the centre;
        ``facade_height`` (M,) m; ``facade_phase`` (M,) m window offset; ``facade_color`` (M, 3).
    sun : float64 (3,) unit vector towards the sun; ``sun_color``, ``ambient``, ``sky_horizon``,
        ``sky_zenith`` float64 (3,) linear RGB radiances.
    texture_seed : int, seed of the ground, facade and sky textures.
    """

    cuboid_center: np.ndarray
    cuboid_half: np.ndarray
    cuboid_rotation: np.ndarray
    cuboid_material: np.ndarray
    cuboid_color: np.ndarray
    cuboid_seed: np.ndarray
    cuboid_object: np.ndarray
    n_targets: int
    ground_material: int
    lot: np.ndarray
    facade_normal: np.ndarray
    facade_distance: np.ndarray
    facade_height: np.ndarray
    facade_phase: np.ndarray
    facade_color: np.ndarray
    sun: np.ndarray
    sun_color: np.ndarray
    ambient: np.ndarray
    sky_horizon: np.ndarray
    sky_zenith: np.ndarray
    texture_seed: int

    def target_boxes(self):
        """The target boxes as :class:`~octotune.dataset.Box` in the scene frame."""
        return tuple(Box(self.cuboid_center[i].copy(), 2.0 * self.cuboid_half[i],
                         self.cuboid_rotation[i].copy()) for i in range(self.n_targets))


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def layout_boxes(layout, yaw, cell=0.4, box_height=0.4):
    """The two boxes of a tetromino layout whose bottom-face centroid is the scene origin.

    Returns a list of ``(center (3,), half (3,), rotation (3, 3))`` in the scene frame (z up, metres);
    box axes: x along the long side, z up.  ``yaw`` rotates the layout about z (radians).
    """
    if layout not in LAYOUTS:
        raise InputError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    rects = np.asarray(LAYOUTS[layout], dtype=float)
    centres = np.column_stack([rects[:, 0] + rects[:, 2] / 2, rects[:, 1] + rects[:, 3] / 2])
    areas = rects[:, 2] * rects[:, 3]
    centroid = (centres * areas[:, None]).sum(axis=0) / areas.sum()  # the 4 cells' centroid
    R = _rot_z(yaw)
    out = []
    for (x0, y0, nx, ny), c in zip(rects, centres):
        centre = R @ np.array([(c[0] - centroid[0]) * cell, (c[1] - centroid[1]) * cell, box_height / 2])
        out.append((centre, np.array([nx * cell / 2, ny * cell / 2, box_height / 2]), R.copy()))
    return out


def make_scene(environment, texture, layout, seed, *, cell=0.4, box_height=0.4) -> Scene:
    """Build a seeded scene (see the module docstring); same arguments give the same scene."""
    if environment not in ENVIRONMENTS:
        raise InputError(f"environment must be one of {', '.join(ENVIRONMENTS)}, got {environment!r}")
    if texture not in TEXTURES:
        raise InputError(f"texture must be one of {', '.join(TEXTURES)}, got {texture!r}")
    if not (cell > 0 and box_height > 0):
        raise InputError(f"cell and box_height must be positive, got {cell!r}, {box_height!r}")
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    cuboids = []  # (center, half, rotation, material, color, texture seed, object id)

    def add(center, half, rot, material, color, obj):
        cuboids.append((center, half, rot, material, color, int(rng.integers(1, 2**58)), obj))

    material = _MAT_VORONOI if texture == "voronoi" else _MAT_PLAIN
    cardboard = np.array([0.42, 0.27, 0.15])
    for i, (c, h, R) in enumerate(layout_boxes(layout, rng.uniform(0, 2 * np.pi), cell, box_height)):
        # Cardboard boxes differ slightly in tint, as real ones do.
        add(c, h, R, material, cardboard * rng.uniform(0.93, 1.07, 3), BOX_ID + i)
    n_targets = len(cuboids)
    axis = rng.uniform(0, np.pi)
    rows = np.array([-rng.uniform(8.5, 10.0), rng.uniform(8.5, 10.5)])
    bay_width, bay_depth = 2.6, 5.0
    lot = np.array([np.cos(axis), np.sin(axis), rows[0], rows[1], bay_width, bay_depth])
    facade_normal = np.zeros((0, 2)); facade_distance = np.zeros(0); facade_height = np.zeros(0)
    facade_phase = np.zeros(0); facade_color = np.zeros((0, 3))
    if environment == "building":
        ground_material = _GROUND_PAVING
        n_facades = 6
        angles = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(n_facades) / n_facades \
            + rng.uniform(-0.15, 0.15, n_facades)
        facade_normal = np.column_stack([np.cos(angles), np.sin(angles)])
        facade_distance = rng.uniform(8.0, 12.0, n_facades)
        facade_height = rng.uniform(5.0, 14.0, n_facades)
        facade_phase = rng.uniform(0.0, 2.8, n_facades)
        bricks = np.array([[0.40, 0.15, 0.09], [0.46, 0.22, 0.12], [0.52, 0.33, 0.19], [0.33, 0.13, 0.09]])
        facade_color = bricks[rng.integers(0, len(bricks), n_facades)]
    else:
        ground_material = _GROUND_ASPHALT
        paints = np.array([[0.75, 0.75, 0.73], [0.45, 0.46, 0.48], [0.03, 0.03, 0.035], [0.50, 0.05, 0.04],
                           [0.05, 0.12, 0.40], [0.20, 0.22, 0.24], [0.60, 0.55, 0.40]])
        bays = [(row, k) for row in (0, 1) for k in range(-6, 6)]
        chosen = rng.choice(len(bays), size=int(rng.integers(4, 8)), replace=False)
        u_axis, v_axis = np.array([lot[0], lot[1], 0.0]), np.array([-lot[1], lot[0], 0.0])
        part = 0
        for b in sorted(chosen):
            row, k = bays[b]
            depth_centre = rows[row] + (-1 if row == 0 else 1) * bay_depth / 2  # the bay lies outside
            along = (k + 0.5) * bay_width
            centre = depth_centre * v_axis + along * u_axis
            R = _rot_z(np.arctan2(v_axis[1], v_axis[0]) + rng.uniform(-0.05, 0.05)
                       + (np.pi if rng.uniform() < 0.5 else 0.0))
            paint = paints[rng.integers(0, len(paints))] * rng.uniform(0.9, 1.1)
            parts = [((0.0, 0.0, 0.65), (2.15, 0.875, 0.35), _MAT_PAINT),
                     ((-0.2, 0.0, 1.22), (1.1, 0.78, 0.22), _MAT_GLASS)]
            parts += [((sx * 1.35, sy * 0.80, 0.30), (0.31, 0.12, 0.30), _MAT_TYRE)
                      for sx in (-1, 1) for sy in (-1, 1)]
            for offset, half, mat in parts:
                add(centre + R @ np.array(offset), np.array(half), R.copy(), mat, paint, CAR_ID + part)
                part += 1
    elevation, azimuth = rng.uniform(np.radians(40), np.radians(60)), rng.uniform(0, 2 * np.pi)
    sun = np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                    np.sin(elevation)])
    centers, halves, rots, mats, cols, seeds, objs = zip(*cuboids)
    return Scene(np.array(centers), np.array(halves), np.array(rots), np.array(mats, dtype=np.int64),
                 np.array(cols), np.array(seeds, dtype=np.int64), np.array(objs, dtype=np.int64),
                 n_targets, ground_material, lot, facade_normal, facade_distance, facade_height,
                 facade_phase, facade_color, sun, np.array([1.05, 1.0, 0.92]), np.array([0.30, 0.33, 0.40]),
                 np.array([0.82, 0.87, 0.93]), np.array([0.40, 0.55, 0.85]), int(rng.integers(1, 2**58)))


# ----------------------------------------------------------------------------------------------------
# Ray caster (numba).  Hash-based textures: no state, so pixels are independent and renders exact.

@njit(cache=True, inline="always")
def _mix64(x):
    # splitmix64 finaliser: a bijective avalanche of 64-bit integers
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, inline="always")
def _hash(seed, a, b, c):
    """64 random bits of (seed, a, b, c), integers: one multiply-xor spread, one avalanche."""
    h = np.uint64(seed) ^ (np.uint64(a + 1073741824) * np.uint64(0x9E3779B97F4A7C15))
    h ^= np.uint64(b + 1073741824) * np.uint64(0xC2B2AE3D27D4EB4F)
    h ^= np.uint64(c + 1073741824) * np.uint64(0x165667B19E3779F9)
    return _mix64(h)


@njit(cache=True, inline="always")
def _part(h, k):
    """The k-th (0..2) 21-bit slice of hash ``h`` as a float in [0, 1)."""
    return float((h >> np.uint64(21 * k)) & np.uint64(0x1FFFFF)) * (1.0 / 2097152.0)


@njit(cache=True)
def _value_noise(seed, x, y):
    """Smooth value noise in [0, 1) with unit lattice spacing."""
    ix, iy = np.floor(x), np.floor(y)
    fx, fy = x - ix, y - iy
    sx, sy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)
    i, j = int(ix), int(iy)
    v00 = _part(_hash(seed, i, j, 0), 0)
    v10 = _part(_hash(seed, i + 1, j, 0), 0)
    v01 = _part(_hash(seed, i, j + 1, 0), 0)
    v11 = _part(_hash(seed, i + 1, j + 1, 0), 0)
    return (v00 * (1 - sx) + v10 * sx) * (1 - sy) + (v01 * (1 - sx) + v11 * sx) * sy


@njit(cache=True, inline="always")
def _detail(footprint, feature):
    """How much of a pattern of size ``feature`` survives a pixel footprint: 1 sharp, 0 averaged.

    A cheap pre-filter against aliasing of fine textures far away."""
    r = footprint / feature
    if r <= 0.35:
        return 1.0
    if r >= 1.5:
        return 0.0
    return (1.5 - r) / 1.15


@njit(cache=True, inline="always")
def _slab_cuboid(k, ox, oy, oz, dx, dy, dz, cc, ch, cr):
    """Entry distance (in units of |d|) and face (2*axis + (1 if +side)) of a ray into cuboid k."""
    px, py, pz = ox - cc[k, 0], oy - cc[k, 1], oz - cc[k, 2]
    tnear, tfar, face = -np.inf, np.inf, -1
    for a in range(3):
        # box-local coordinates: R^T (o - c) and R^T d
        lo = cr[k, 0, a] * px + cr[k, 1, a] * py + cr[k, 2, a] * pz
        ld = cr[k, 0, a] * dx + cr[k, 1, a] * dy + cr[k, 2, a] * dz
        h = ch[k, a]
        if abs(ld) < 1e-15:
            if abs(lo) > h:
                return np.inf, -1
            continue
        t1, t2 = (-h - lo) / ld, (h - lo) / ld
        side = 0
        if t1 > t2:
            t1, t2 = t2, t1
            side = 1
        if t1 > tnear:
            tnear, face = t1, 2 * a + side
        if t2 < tfar:
            tfar = t2
    if tnear > tfar or tnear < 1e-9:
        return np.inf, -1
    return tnear, face


@njit(cache=True, inline="always")
def _sphere_miss(k, ox, oy, oz, ux, uy, uz, cc, crad):
    """True if the ray (unit direction u) certainly misses cuboid k's bounding sphere."""
    vx, vy, vz = cc[k, 0] - ox, cc[k, 1] - oy, cc[k, 2] - oz
    tca = vx * ux + vy * uy + vz * uz
    r = crad[k]
    if tca < -r:
        return True
    return vx * vx + vy * vy + vz * vz - tca * tca > r * r


@njit(cache=True, inline="always")
def _trace(ox, oy, oz, dx, dy, dz, cc, ch, cr, crad, cull, n_targets, fac_n, fac_d, fac_h):
    """First hit of the ray o + t d (t > 0): (t, hit kind, cuboid/facade index, cuboid face).

    ``cull`` float64 (2,): see :func:`_in_shadow`, and the top height of environment cuboids (m)."""
    dlen = np.sqrt(dx * dx + dy * dy + dz * dz)
    ux, uy, uz = dx / dlen, dy / dlen, dz / dlen
    best, kind, index, face = np.inf, _HIT_SKY, -1, -1
    for k in range(n_targets):
        t, f = _slab_cuboid(k, ox, oy, oz, dx, dy, dz, cc, ch, cr)
        if t < best:
            best, kind, index, face = t, _HIT_CUBOID, k, f
    if dz < 0:
        t = -oz / dz
        if t < best:
            best, kind, index, face = t, _HIT_GROUND, -1, -1
    if best < np.inf:
        # Environment objects lie outside the clear disc; the segment from the camera (inside it)
        # to a hit inside it stays inside (convexity), so nothing in the environment is nearer.
        hx, hy = ox + best * dx, oy + best * dy
        if hx * hx + hy * hy < CLEAR_RADIUS * CLEAR_RADIUS:
            return best, kind, index, face
    n_env_end = cc.shape[0]
    horizontal = np.sqrt(dx * dx + dy * dy)
    if dz > 0 and oz + dz * (CLEAR_RADIUS - np.sqrt(ox * ox + oy * oy)) / max(horizontal, 1e-300) > cull[1]:
        n_env_end = n_targets  # rising above every car before it reaches the clear disc's edge
    for k in range(n_targets, n_env_end):
        if _sphere_miss(k, ox, oy, oz, ux, uy, uz, cc, crad):
            continue
        t, f = _slab_cuboid(k, ox, oy, oz, dx, dy, dz, cc, ch, cr)
        if t < best:
            best, kind, index, face = t, _HIT_CUBOID, k, f
    # The facades bound a convex region holding the camera: the ray leaves through the nearest one.
    exit_t, exit_k = np.inf, -1
    for k in range(fac_n.shape[0]):
        dn = dx * fac_n[k, 0] + dy * fac_n[k, 1]
        if dn > 0:
            t = (fac_d[k] - ox * fac_n[k, 0] - oy * fac_n[k, 1]) / dn
            if t < exit_t:
                exit_t, exit_k = t, k
    if exit_k >= 0 and exit_t < best and oz + exit_t * dz <= fac_h[exit_k]:
        best, kind, index, face = exit_t, _HIT_FACADE, exit_k, -1
    return best, kind, index, face


@njit(cache=True, inline="always")
def _in_shadow(px, py, pz, sx, sy, sz, cc, ch, cr, crad, n_targets, cull):
    """True if a cuboid blocks the sun (unit direction s) from point p.

    Environment cuboids lie beyond CLEAR_RADIUS and below a height whose shadow reaches at most
    ``CLEAR_RADIUS - sqrt(cull[0])`` horizontally: points nearer the centre than that skip them."""
    n = n_targets if px * px + py * py < cull[0] else cc.shape[0]
    for k in range(n):
        if _sphere_miss(k, px, py, pz, sx, sy, sz, cc, crad):
            continue
        t, f = _slab_cuboid(k, px, py, pz, sx, sy, sz, cc, ch, cr)
        if t < np.inf:
            return True
    return False


@njit(cache=True)
def _voronoi(seed, u, v, footprint):
    """Albedo of a Voronoi poster at face coordinates (u, v) m: random colour of the nearest seed of a
    jittered grid of VORONOI_CELL spacing (mean polygon VORONOI_CELL^2)."""
    s = VORONOI_CELL
    gu, gv = u / s, v / s
    ci, cj = int(np.floor(gu)), int(np.floor(gv))
    best, bi, bj = np.inf, 0, 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            h = _hash(seed, ci + di, cj + dj, 1)
            qu = ci + di + 0.1 + 0.8 * _part(h, 0) - gu
            qv = cj + dj + 0.1 + 0.8 * _part(h, 1) - gv
            d2 = qu * qu + qv * qv
            if d2 < best:
                best, bi, bj = d2, ci + di, cj + dj
    h = _hash(seed, bi, bj, 2)
    w = _detail(footprint, s)
    r, g, b = 0.0, 0.0, 0.0
    for k in range(3):
        # printed colours: uniform in sRGB-ish [0.12, 1], to linear albedo
        c = (0.12 + 0.88 * _part(h, k)) ** 2.2 * 0.85
        c = w * c + (1 - w) * 0.27
        if k == 0:
            r = c
        elif k == 1:
            g = c
        else:
            b = c
    return r, g, b


@njit(cache=True)
def _cardboard(seed, u, v, footprint, cr_, cg_, cb_):
    """Near-uniform brown cardboard: faint blotches and fibres (a few per cent)."""
    m = 1.0 + 0.03 * (_value_noise(seed, u * 5.0, v * 5.0) - 0.5)
    w = _detail(footprint, 0.004)
    m += w * 0.01 * (_part(_hash(seed, int(np.floor(u * 250)), int(np.floor(v * 250)), 3), 0) - 0.5)
    return cr_ * m, cg_ * m, cb_ * m


@njit(cache=True)
def _ground_albedo(material, seed, x, y, footprint, lot):
    # paving/lot axes
    a = x * lot[0] + y * lot[1]
    b = -x * lot[1] + y * lot[0]
    if material == _GROUND_PAVING:
        size, joint = 0.4, 0.008
        ia, ib = int(np.floor(a / size)), int(np.floor(b / size))
        fa, fb = a - ia * size, b - ib * size
        h = _hash(seed, ia, ib, 4)
        slab = 0.30 + 0.12 * _part(h, 0)
        tint = 0.04 * (_part(h, 1) - 0.5)
        w = _detail(footprint, 0.02)
        if fa < joint or fb < joint:
            base = w * 0.12 + (1 - w) * slab
        else:
            base = slab
        wg = _detail(footprint, 0.012)
        grain = 1.0 + wg * 0.16 * (_part(_hash(seed, int(np.floor(a * 80)), int(np.floor(b * 80)), 5), 0) - 0.5)
        base *= grain
        return base * (1.0 + tint), base, base * (1.0 - tint)
    # asphalt: dark aggregate grain on slow patches, white bay lines near the car rows
    patch = 0.85 + 0.3 * _value_noise(seed, a * 0.7, b * 0.7)
    wg = _detail(footprint, 0.015)
    grain = 1.0 + wg * 0.5 * (_part(_hash(seed, int(np.floor(a * 70)), int(np.floor(b * 70)), 6), 0) - 0.5)
    base = 0.10 * patch * grain
    r, g, bb = base, base, base * 1.05
    line = 0.12
    wl = _detail(footprint, line)
    for row in range(2):
        b0 = lot[2 + row]
        inner = b - b0 if row == 1 else b0 - b  # depth into the bay row, away from the centre
        if -line / 2 <= inner <= lot[5]:
            near_front = abs(inner) < line / 2
            k = np.floor(a / lot[4] + 0.5)
            on_separator = abs(a - k * lot[4]) < line / 2 and abs(k) <= 6 and inner >= 0
            if near_front and abs(a) < 6.0 * lot[4] or on_separator:
                paint = 0.55 * wl + (1 - wl) * base
                r, g, bb = paint, paint, paint * 0.95
    return r, g, bb


@njit(cache=True)
def _facade_albedo(seed, k, u, v, height, footprint, color):
    """Brick wall with windows; (u, v) m along the wall and above the ground."""
    floor_v = v % 3.0
    wu = u % 2.8
    if 0.9 <= floor_v <= 2.3 and 0.7 <= wu <= 2.1 and v < height - 0.6:
        frame = 0.06
        if floor_v < 0.9 + frame or floor_v > 2.3 - frame or wu < 0.7 + frame or wu > 2.1 - frame:
            return 0.55, 0.55, 0.52
        g = 0.03 + 0.02 * _value_noise(seed + k, u * 0.5, v * 0.5)
        return g, g * 1.1, g * 1.35
    brick_h, brick_l, mortar = 0.075, 0.225, 0.01
    row = int(np.floor(v / brick_h))
    uu = u + (0.5 * brick_l if row % 2 else 0.0)
    col = int(np.floor(uu / brick_l))
    fu, fv = uu - col * brick_l, v - row * brick_h
    h = _hash(seed + k, col, row, 7)
    m = 0.75 + 0.5 * _part(h, 0)
    w = _detail(footprint, brick_h)
    mortar_c = (0.50, 0.48, 0.45)
    frac = 0.16  # mortar share of the wall area, for the averaged colour
    if fu < mortar or fv < mortar:
        wm = _detail(footprint, 2 * mortar)
        r = wm * mortar_c[0] + (1 - wm) * ((1 - frac) * color[0] + frac * mortar_c[0])
        g = wm * mortar_c[1] + (1 - wm) * ((1 - frac) * color[1] + frac * mortar_c[1])
        b = wm * mortar_c[2] + (1 - wm) * ((1 - frac) * color[2] + frac * mortar_c[2])
        return r, g, b
    m = w * m + (1 - w) * 1.0
    return color[0] * m, color[1] * m * (0.95 + 0.1 * _part(h, 1)), color[2] * m


@njit(cache=True, inline="always")
def _radiance(ox, oy, oz, dx, dy, dz, pixel_angle, cc, ch, cr, crad, cull, cmat, ccol, cseed, n_targets,
              ground_material, lot, fac_n, fac_d, fac_h, fac_phase, fac_col, sun, sun_col, ambient,
              sky_h, sky_z, tseed):
    """Linear RGB radiance seen along o + t d, and (t, kind, index) of the hit."""
    t, kind, index, face = _trace(ox, oy, oz, dx, dy, dz, cc, ch, cr, crad, cull, n_targets, fac_n, fac_d, fac_h)
    dlen = np.sqrt(dx * dx + dy * dy + dz * dz)
    if kind == _HIT_SKY:
        e = max(dz / dlen, 0.0) ** 0.5
        n = 1.0 + 0.015 * (_value_noise(tseed, dx / dlen * 4.0 + 7.0, dy / dlen * 4.0 + dz / dlen * 3.0) - 0.5)
        return ((sky_h[0] + (sky_z[0] - sky_h[0]) * e) * n, (sky_h[1] + (sky_z[1] - sky_h[1]) * e) * n,
                (sky_h[2] + (sky_z[2] - sky_h[2]) * e) * n, t, kind, index)
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    if kind == _HIT_GROUND:
        nx, ny, nz = 0.0, 0.0, 1.0
    elif kind == _HIT_FACADE:
        nx, ny, nz = -fac_n[index, 0], -fac_n[index, 1], 0.0
    else:
        a = face // 2
        sgn = 1.0 if face % 2 == 1 else -1.0
        nx, ny, nz = sgn * cr[index, 0, a], sgn * cr[index, 1, a], sgn * cr[index, 2, a]
    cos_i = max(abs(nx * dx + ny * dy + nz * dz) / dlen, 0.05)
    footprint = t * dlen * pixel_angle / cos_i  # metres on the surface per (sub)pixel
    if kind == _HIT_GROUND:
        ar, ag, ab = _ground_albedo(ground_material, tseed, px, py, footprint, lot)
    elif kind == _HIT_FACADE:
        u = -px * fac_n[index, 1] + py * fac_n[index, 0] + fac_phase[index]
        ar, ag, ab = _facade_albedo(tseed, index, u, pz, fac_h[index], footprint, fac_col[index])
    else:
        a = face // 2
        qx, qy, qz = px - cc[index, 0], py - cc[index, 1], pz - cc[index, 2]
        l0 = cr[index, 0, 0] * qx + cr[index, 1, 0] * qy + cr[index, 2, 0] * qz + ch[index, 0]
        l1 = cr[index, 0, 1] * qx + cr[index, 1, 1] * qy + cr[index, 2, 1] * qz + ch[index, 1]
        l2 = cr[index, 0, 2] * qx + cr[index, 1, 2] * qy + cr[index, 2, 2] * qz + ch[index, 2]
        # face coordinates in metres from the face's corner: the two box axes other than the normal
        u, v = (l1, l2) if a == 0 else ((l0, l2) if a == 1 else (l0, l1))
        mat = cmat[index]
        if mat == _MAT_VORONOI:
            ar, ag, ab = _voronoi(cseed[index] * 6 + face, u, v, footprint)
        elif mat == _MAT_PLAIN:
            ar, ag, ab = _cardboard(cseed[index] * 6 + face, u, v, footprint,
                                    ccol[index, 0], ccol[index, 1], ccol[index, 2])
        elif mat == _MAT_PAINT or (mat == _MAT_GLASS and face == 5):
            ar, ag, ab = ccol[index, 0], ccol[index, 1], ccol[index, 2]
        elif mat == _MAT_GLASS:
            ar, ag, ab = 0.025, 0.03, 0.04
        else:
            ar, ag, ab = 0.025, 0.025, 0.025
    lambert = nx * sun[0] + ny * sun[1] + nz * sun[2]
    if lambert > 0 and _in_shadow(px + 1e-6 * nx, py + 1e-6 * ny, pz + 1e-6 * nz, sun[0], sun[1], sun[2],
                                  cc, ch, cr, crad, n_targets, cull):
        lambert = 0.0
    lambert = max(lambert, 0.0)
    return (ar * (ambient[0] + sun_col[0] * lambert), ag * (ambient[1] + sun_col[1] * lambert),
            ab * (ambient[2] + sun_col[2] * lambert), t, kind, index)


@njit(cache=True, parallel=True)
def _render_kernel(T_sc, fx, fy, cx, cy, width, height, ss, want_geometry, cc, ch, cr, crad, cull, cmat, ccol,
                   cseed, cobj, n_targets, ground_material, lot, fac_n, fac_d, fac_h, fac_phase, fac_col,
                   sun, sun_col, ambient, sky_h, sky_z, tseed, rgb, depth, ids):
    ox, oy, oz = T_sc[0, 3], T_sc[1, 3], T_sc[2, 3]
    pixel_angle = 1.0 / (fx * ss)
    inv = 1.0 / (ss * ss)
    for v in prange(height):
        for u in range(width):
            r, g, b = 0.0, 0.0, 0.0
            for i in range(ss):
                for j in range(ss):
                    # sub-pixel centres; pixel (u, v) spans u - 0.5 .. u + 0.5
                    xn = (u - 0.5 + (j + 0.5) / ss - cx) / fx
                    yn = (v - 0.5 + (i + 0.5) / ss - cy) / fy
                    dx = T_sc[0, 0] * xn + T_sc[0, 1] * yn + T_sc[0, 2]
                    dy = T_sc[1, 0] * xn + T_sc[1, 1] * yn + T_sc[1, 2]
                    dz = T_sc[2, 0] * xn + T_sc[2, 1] * yn + T_sc[2, 2]
                    sr, sg, sb, _, _, _ = _radiance(ox, oy, oz, dx, dy, dz, pixel_angle, cc, ch, cr, crad, cull,
                                                    cmat, ccol, cseed, n_targets, ground_material, lot,
                                                    fac_n, fac_d, fac_h, fac_phase, fac_col, sun, sun_col,
                                                    ambient, sky_h, sky_z, tseed)
                    r += sr
                    g += sg
                    b += sb
            rgb[v, u, 0] = r * inv
            rgb[v, u, 1] = g * inv
            rgb[v, u, 2] = b * inv
            if want_geometry:
                # the pixel-centre ray; its direction has unit z in the camera, so t is the depth
                xn, yn = (u - cx) / fx, (v - cy) / fy
                dx = T_sc[0, 0] * xn + T_sc[0, 1] * yn + T_sc[0, 2]
                dy = T_sc[1, 0] * xn + T_sc[1, 1] * yn + T_sc[1, 2]
                dz = T_sc[2, 0] * xn + T_sc[2, 1] * yn + T_sc[2, 2]
                t, kind, index, face = _trace(ox, oy, oz, dx, dy, dz, cc, ch, cr, crad, cull, n_targets,
                                              fac_n, fac_d, fac_h)
                depth[v, u] = t
                if kind == _HIT_SKY:
                    ids[v, u] = SKY_ID
                elif kind == _HIT_GROUND:
                    ids[v, u] = GROUND_ID
                elif kind == _HIT_FACADE:
                    ids[v, u] = FACADE_ID + index
                else:
                    ids[v, u] = cobj[index]


#: Sensor model (8-bit units after gamma): exposure, vignetting at the image corners, noise.
EXPOSURE = 0.8
VIGNETTING = 0.28      # relative fall-off of linear intensity at the image corners
NOISE_SIGMA = 1.8      # Gaussian read/shot noise, DN
RIGHT_GAIN = 0.965     # the right camera is slightly darker ...
RIGHT_OFFSET = 1.5     # ... and has a slightly higher black level (DN)


def render_linear(scene: Scene, camera: Camera, T_sc, *, supersample=2, with_geometry=False):
    """Ray cast one view.

    Parameters
    ----------
    scene : Scene
    camera : Camera, intrinsics in pixels (pixel-centre convention: pixel (u, v) is centred at u, v).
    T_sc : float64 (4, 4), camera-to-scene pose (camera: x right, y down, z forward; metres).
    supersample : int, rays per pixel = supersample**2 (box filter).
    with_geometry : bool, also return depth and object ids at the pixel centres.

    Returns
    -------
    rgb : float32 (H, W, 3) linear radiance; and if ``with_geometry``: ``depth`` float64 (H, W), metres
    along the principal axis (inf for sky), ``ids`` int32 (H, W) object ids (``SKY_ID``, ...).
    """
    T_sc = np.ascontiguousarray(T_sc, dtype=np.float64)
    H, W = camera.height, camera.width
    rgb = np.empty((H, W, 3), np.float32)
    depth = np.empty((H, W) if with_geometry else (1, 1), np.float64)
    ids = np.empty((H, W) if with_geometry else (1, 1), np.int32)
    radius = np.linalg.norm(scene.cuboid_half, axis=1)
    env = slice(scene.n_targets, None)
    # highest corner of any environment cuboid: centre z + sum_j |R_zj| half_j
    top = (scene.cuboid_center[env, 2] + np.einsum("kj,kj->k", np.abs(scene.cuboid_rotation[env, 2, :]),
                                                   scene.cuboid_half[env])).max(initial=0.0)
    reach = top * np.sqrt(1.0 - scene.sun[2] ** 2) / scene.sun[2]  # longest environment shadow, m
    cull = np.array([max(CLEAR_RADIUS - reach, 0.0) ** 2, top])
    _render_kernel(T_sc, camera.fx, camera.fy, camera.cx, camera.cy, W, H, int(supersample),
                   bool(with_geometry), scene.cuboid_center, scene.cuboid_half, scene.cuboid_rotation, radius, cull,
                   scene.cuboid_material, scene.cuboid_color, scene.cuboid_seed, scene.cuboid_object,
                   scene.n_targets, scene.ground_material, scene.lot, scene.facade_normal,
                   scene.facade_distance, scene.facade_height, scene.facade_phase, scene.facade_color,
                   scene.sun, scene.sun_color, scene.ambient, scene.sky_horizon, scene.sky_zenith,
                   scene.texture_seed, rgb, depth, ids)
    return (rgb, depth, ids) if with_geometry else rgb


@functools.lru_cache(maxsize=8)
def _vignetting(camera: Camera) -> np.ndarray:
    """float32 (H, W, 1) gain: 1 at the principal point, 1 - VIGNETTING at the farthest corner."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
    r2 = (u - camera.cx) ** 2 + (v - camera.cy) ** 2
    gain = (1.0 - VIGNETTING * r2 / r2.max()).astype(np.float32)[..., None]
    gain.flags.writeable = False
    return gain


def expose(rgb, camera: Camera, right: bool, rng: np.random.Generator) -> np.ndarray:
    """Sensor model: linear radiance float32 (H, W, 3) -> uint8 BGR image (H, W, 3) for cv2.imwrite.

    Exposure and vignetting on linear intensity, clipping, gamma 1/2.2 to 8-bit units, Gaussian noise
    of NOISE_SIGMA DN; the right camera has RIGHT_GAIN and RIGHT_OFFSET."""
    gain = np.float32(EXPOSURE * (RIGHT_GAIN if right else 1.0))
    lin = rgb * _vignetting(camera)
    lin *= gain
    np.clip(lin, 0.0, 1.0, out=lin)
    dn = np.power(lin, np.float32(1 / 2.2), out=lin)
    dn *= np.float32(255.0)
    noise = rng.standard_normal(dn.shape, dtype=np.float32)
    noise *= np.float32(NOISE_SIGMA)
    dn += noise
    if right:
        dn += np.float32(RIGHT_OFFSET)
    np.rint(dn, out=dn)
    np.clip(dn, 0, 255, out=dn)
    return np.ascontiguousarray(dn.astype(np.uint8)[..., ::-1])


def render_pair(scene: Scene, camera: Camera, T_sc, *, seed=0, frame=0, supersample=2, with_geometry=False):
    """Render a rectified stereo pair whose LEFT camera has pose ``T_sc`` (4, 4) camera-to-scene.

    The right camera sits ``camera.baseline`` metres along the left camera's x axis, with the same
    intrinsics and orientation (a rectified pair).  ``seed`` and ``frame`` seed the sensor noise.

    Returns
    -------
    left, right : uint8 (H, W, 3) BGR images; and if ``with_geometry``: the LEFT view's ``depth``
    float64 (H, W) metres along the principal axis (inf for sky) and ``ids`` int32 (H, W).
    """
    T_sc = np.asarray(T_sc, dtype=np.float64)
    T_right = T_sc @ pose_matrix(np.eye(3), [camera.baseline, 0.0, 0.0])
    out_left = render_linear(scene, camera, T_sc, supersample=supersample, with_geometry=with_geometry)
    rgb_right = render_linear(scene, camera, T_right, supersample=supersample)
    rgb_left = out_left[0] if with_geometry else out_left
    images = []
    for side, rgb in enumerate((rgb_left, rgb_right)):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(9, frame, side)))
        images.append(expose(rgb, camera, side == 1, rng))
    if with_geometry:
        return images[0], images[1], out_left[1], out_left[2]
    return images[0], images[1]


# ----------------------------------------------------------------------------------------------------
# Camera path, keyframes and simulated SLAM error.

def look_at(position, target):
    """Camera-to-scene rotation (3, 3) of a camera at ``position`` looking at ``target`` (scene, z up),
    with no roll: camera x right (horizontal), y down, z forward."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _axis_angle(v):
    """Rotation matrix of the rotation vector v (3,) (radians)."""
    angle = np.linalg.norm(v)
    if angle < 1e-15:
        return np.eye(3)
    k = v / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def _smooth(rng, phase, amplitude):
    """A smooth random signal of RMS ~``amplitude`` at the orbit phases (radians): 3 sinusoids."""
    freq = rng.uniform(0.6, 4.0, 3)
    shift = rng.uniform(0, 2 * np.pi, 3)
    weight = rng.uniform(0.5, 1.0, 3)
    weight *= amplitude * np.sqrt(2.0) / np.sqrt((weight ** 2).sum())
    return (weight[:, None] * np.sin(freq[:, None] * phase[None, :] + shift[:, None])).sum(axis=0)


def camera_path(frames, seed, *, radius=2.96, camera_height=1.0, target_height=0.2):
    """True left-camera poses (frames, 4, 4), camera-to-scene: two anticlockwise orbits (seen from
    above) of ``radius`` m at ``camera_height`` m, facing the point ``target_height`` m above the
    centre, with smooth handheld jitter (a few cm, about a degree)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2,)))
    start = rng.uniform(0, 2 * np.pi)
    phase = 4 * np.pi * np.arange(frames) / frames
    radial, along, vertical = (_smooth(rng, phase, a) for a in (0.05, 0.04, 0.025))
    yaw, pitch, roll = (_smooth(rng, phase, np.radians(a)) for a in (1.5, 1.0, 0.8))
    angle = start + phase + along / radius
    poses = np.empty((frames, 4, 4))
    for i in range(frames):
        r = radius + radial[i]
        position = np.array([r * np.cos(angle[i]), r * np.sin(angle[i]), camera_height + vertical[i]])
        R = look_at(position, [0.0, 0.0, target_height])
        # handheld wobble in the camera frame: yaw about y (down), pitch about x, roll about z
        R = R @ _axis_angle(np.array([pitch[i], yaw[i], roll[i]]))
        poses[i] = pose_matrix(R, position)
    return poses


def choose_keyframes(frames, keyframes, seed):
    """Keyframe frame indices (keyframes,) int64: frame 0 first, then one per equal bin of the
    remaining frames at a seeded position near the bin's middle (roughly even, irregular)."""
    if not 1 <= keyframes <= frames:
        raise InputError(f"keyframes must be between 1 and frames ({frames}), got {keyframes}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(3,)))
    if keyframes == 1:
        return np.zeros(1, np.int64)
    edges = 1 + (frames - 1) * np.arange(keyframes) / (keyframes - 1)  # keyframes-1 bins over 1..frames-1
    lo, hi = edges[:-1], edges[1:]
    pos = (lo + hi) / 2 + rng.uniform(-0.35, 0.35, keyframes - 1) * (hi - lo)
    idx = np.clip(np.floor(pos), np.ceil(lo - 1e-9), np.ceil(hi - 1e-9) - 1).astype(np.int64)
    return np.concatenate([[0], idx])


def slam_estimate(T_sc, seed, *, slam_drift=0.003, slam_jitter=0.005, radius=2.96):
    """Simulated ORB-SLAM2 keyframe poses in ITS world frame (the first estimated camera frame).

    Parameters
    ----------
    T_sc : float64 (K, 4, 4), true keyframe poses camera-to-scene.
    slam_drift : float
        Drift per metre of path: the position error grows as ``slam_drift * s`` (metres, ``s`` = path
        length from the first keyframe) along a seeded direction, and the heading error as
        ``slam_drift * s / radius`` radians (the same displacement at the orbit centre).
    slam_jitter : float
        Independent per-keyframe noise: ``slam_jitter`` m (std, per axis) of position and
        ``slam_jitter / radius`` rad (std, per axis) of orientation.  The first keyframe is exact.

    Returns
    -------
    T_wc : float64 (K, 4, 4), estimated keyframe poses relative to the first keyframe.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(4,)))
    positions = T_sc[:, :3, 3]
    path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(positions, axis=0), axis=1))])
    direction = rng.normal(size=3) * [1.0, 1.0, 0.3]
    direction /= np.linalg.norm(direction)
    heading_sign = rng.choice([-1.0, 1.0])
    estimate = T_sc.copy()
    for k in range(1, len(T_sc)):
        s = path[k]
        R = _rot_z(heading_sign * slam_drift * s / radius) @ _axis_angle(rng.normal(0, slam_jitter / radius, 3))
        estimate[k, :3, :3] = R @ T_sc[k, :3, :3]
        estimate[k, :3, 3] = positions[k] + slam_drift * s * direction + rng.normal(0, slam_jitter, 3)
    T_wc = rigid_inverse(estimate[0]) @ estimate
    T_wc[0] = np.eye(4)  # exactly, as ORB-SLAM2 writes its first keyframe
    return T_wc


def rigid_inverse(T):
    """Inverse of rigid transforms (..., 4, 4): (R, t) -> (R^T, -R^T t)."""
    T = np.asarray(T, dtype=np.float64)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return pose_matrix(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


# ----------------------------------------------------------------------------------------------------
# The data set.

def _write_pair(root, stamp_ns, left, right):
    for side, image in (("left", left), ("right", right)):
        path = root / side / f"{stamp_ns}.png"
        if not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 3]):
            raise OSError(f"{path}: could not write the image")


def render_thumbnail(environment, texture, layout="T", seed=0, *, size=(320, 180), render_size=(1280, 720)):
    """The first left image of a data set, rendered at ``render_size`` and downscaled (area average)
    to ``size``: uint8 BGR (h, w, 3), for documentation."""
    scene = make_scene(environment, texture, layout, seed)
    T_sc = camera_path(120, seed)[0]
    left, _ = render_pair(scene, zed_camera(*render_size), T_sc, seed=seed)
    return cv2.resize(left, size, interpolation=cv2.INTER_AREA)


def zed_camera(width=1280, height=720) -> Camera:
    """DESIGN.md's ZED HD720 calibration, scaled to ``width`` x ``height`` pixels."""
    camera = Camera(**ZED_HD720)
    return camera if (width, height) == (camera.width, camera.height) else camera.scaled(width, height)


def render_dataset(out_dir, environment, texture, layout, seed, *, width=1280, height=720, frames=120,
                   keyframes=40, cell=0.4, box_height=0.4, radius=2.96, camera_height=1.0,
                   slam_drift=0.003, slam_jitter=0.005, supersample=2) -> DatasetInfo:
    """Render a synthetic data set into ``out_dir`` (atomically: a temporary directory, then renamed).

    Parameters
    ----------
    out_dir : path of the data set directory (replaced if it exists).
    environment : "building" | "parking"; texture : "voronoi" | "plain"; layout : "I" | "O" | "T" |
        "L" | "S"; seed : int, the only source of randomness (same seed, same bytes).
    width, height : image size in pixels; the ZED HD720 calibration is scaled to it.
    frames : frames over the two orbits, 15 per second; keyframes : how many of them are keyframes.
    cell, box_height : tetromino cell edge and box height, metres.
    radius, camera_height : the orbit's radius and height above the ground, metres.
    slam_drift, slam_jitter : simulated SLAM error, see :func:`slam_estimate` (per metre; metres).
    supersample : rays per pixel side.

    Returns
    -------
    DatasetInfo as written to ``dataset.yaml``.
    """
    if width <= 0 or height <= 0:
        raise InputError(f"width and height must be positive, got {width}x{height}")
    if frames < 1:
        raise InputError(f"frames must be at least 1, got {frames}")
    if supersample < 1:
        raise InputError(f"supersample must be at least 1, got {supersample}")
    if not 0.5 <= radius <= CLEAR_RADIUS - 1.0:
        raise InputError(f"radius must be between 0.5 and {CLEAR_RADIUS - 1.0} m, got {radius}")
    scene = make_scene(environment, texture, layout, seed, cell=cell, box_height=box_height)
    camera = zed_camera(width, height)
    key_index = choose_keyframes(frames, keyframes, seed)
    T_sc = camera_path(frames, seed, radius=radius, camera_height=camera_height, target_height=box_height / 2)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5,)))
    stamps_ns = int(rng.integers(10_000_000_000, 90_000_000_000)) + FRAME_INTERVAL_NS * np.arange(frames)

    T_ws = rigid_inverse(T_sc[0])          # world = the first keyframe's true camera frame
    T_wc_true = T_ws @ T_sc
    T_wc_true[0] = np.eye(4)
    ground_normal = T_ws[:3, :3] @ np.array([0.0, 0.0, 1.0])
    ground = Ground(ground_normal, float(-ground_normal @ T_ws[:3, 3]))
    boxes = tuple(Box(T_ws[:3, :3] @ b.center + T_ws[:3, 3], b.size, T_ws[:3, :3] @ b.rotation)
                  for b in scene.target_boxes())
    extra = {"generator": "octotune.synth", "seed": int(seed), "frames": int(frames),
             "keyframes": int(keyframes), "frame_interval_ns": FRAME_INTERVAL_NS, "cell": float(cell),
             "box_height": float(box_height), "radius": float(radius), "camera_height": float(camera_height),
             "slam_drift": float(slam_drift), "slam_jitter": float(slam_jitter),
             "supersample": int(supersample)}
    info = DatasetInfo(f"{environment}-{texture}-{layout}", environment, texture, layout, camera, ground,
                       boxes, extra)
    T_wc_slam = slam_estimate(T_sc[key_index], seed, slam_drift=slam_drift, slam_jitter=slam_jitter,
                              radius=radius)
    with atomic_dir(out_dir) as tmp, ThreadPoolExecutor(max_workers=1) as writer:
        (tmp / "left").mkdir()
        (tmp / "right").mkdir()
        pending = None
        for i in range(frames):
            pair = render_pair(scene, camera, T_sc[i], seed=seed, frame=i, supersample=supersample)
            if pending is not None:
                pending.result()
            # PNG encoding (it releases the GIL) overlaps the next frame's ray casting
            pending = writer.submit(_write_pair, tmp, int(stamps_ns[i]), *pair)
        if pending is not None:
            pending.result()
        (tmp / "dataset.yaml").write_text(dump_dataset(info))
        (tmp / "KeyFrameTrajectory.txt").write_text(
            format_tum(stamps_ns[key_index] / 1e9, T_wc_slam, orbslam=True))
        (tmp / "groundtruth.txt").write_text(
            format_tum(stamps_ns / 1e9, T_wc_true, orbslam=False,
                       header="timestamp tx ty tz qx qy qz qw: true T_wc of every frame (world = first keyframe)"))
    return info


# ----------------------------------------------------------------------------------------------------
# Command line: octotune synth OUT_DIR --environment E --texture T --layout L --seed N

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", metavar="OUT_DIR", help="data set directory to write (replaced)")
    parser.add_argument("--environment", required=True, choices=ENVIRONMENTS)
    parser.add_argument("--texture", required=True, choices=TEXTURES)
    parser.add_argument("--layout", required=True, choices=tuple(LAYOUTS))
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--width", type=int, default=1280, help="image width, px (default 1280)")
    parser.add_argument("--height", type=int, default=720, help="image height, px (default 720)")
    parser.add_argument("--frames", type=int, default=120, help="frames over two orbits (default 120)")
    parser.add_argument("--keyframes", type=int, default=40, help="keyframes among them (default 40)")
    parser.add_argument("--supersample", type=int, default=2, help="rays per pixel side (default 2)")


def run(args) -> int:
    info = render_dataset(args.out_dir, args.environment, args.texture, args.layout, args.seed,
                          width=args.width, height=args.height, frames=args.frames,
                          keyframes=args.keyframes, supersample=args.supersample)
    print(f"{args.out_dir}: {info.name}, {args.frames} frames ({args.keyframes} keyframes), "
          f"{info.camera.width}x{info.camera.height}")
    return 0
