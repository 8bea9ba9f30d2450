"""TUM trajectory files (``t tx ty tz qx qy qz qw``) and Hamilton quaternions.

A line holds a timestamp in seconds, the camera centre ``t`` in metres and the unit quaternion
``(qx, qy, qz, qw)`` of the rotation world_from_camera, i.e. the pose ``T_wc`` (camera to world).
This is the format of ORB-SLAM2's ``KeyFrameTrajectory.txt`` and of TUM RGB-D ground truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError, where

#: Largest accepted deviation of a quaternion's norm from 1 (7 printed digits give ~1e-7).
QUATERNION_NORM_TOLERANCE = 1e-3


def quat_to_rot(q) -> np.ndarray:
    """Rotation matrices of Hamilton unit quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4), order ``(qx, qy, qz, qw)``; normalised here.

    Returns
    -------
    R : float64 array, shape (..., 3, 3), with ``R @ v`` rotating column vectors ``v``.
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    R = np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1)
    return R.reshape(q.shape[:-1] + (3, 3))


def rot_to_quat(R) -> np.ndarray:
    """Hamilton unit quaternions ``(qx, qy, qz, qw)`` of rotation matrices, with ``qw >= 0``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3), proper rotations.

    Returns
    -------
    q : float64 array, shape (..., 4).  The sign is fixed (``qw >= 0``; for ``qw == 0`` the first
        non-zero component is positive) so that equal rotations give equal numbers.
    """
    R = np.asarray(R, dtype=np.float64)
    m = R.reshape(-1, 3, 3)
    trace = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    # Shepperd's method: divide by the largest of 4w^2, 4x^2, 4y^2, 4z^2 for accuracy.
    cand = np.stack([trace, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    pick = np.argmax(cand, axis=1)
    q = np.empty((m.shape[0], 4))
    for i in range(m.shape[0]):
        a = m[i]
        if pick[i] == 0:
            s = 2.0 * np.sqrt(max(1.0 + trace[i], 0.0))
            q[i] = [(a[2, 1] - a[1, 2]) / s, (a[0, 2] - a[2, 0]) / s, (a[1, 0] - a[0, 1]) / s, s / 4]
        elif pick[i] == 1:
            s = 2.0 * np.sqrt(max(1.0 + a[0, 0] - a[1, 1] - a[2, 2], 0.0))
            q[i] = [s / 4, (a[0, 1] + a[1, 0]) / s, (a[0, 2] + a[2, 0]) / s, (a[2, 1] - a[1, 2]) / s]
        elif pick[i] == 2:
            s = 2.0 * np.sqrt(max(1.0 + a[1, 1] - a[0, 0] - a[2, 2], 0.0))
            q[i] = [(a[0, 1] + a[1, 0]) / s, s / 4, (a[1, 2] + a[2, 1]) / s, (a[0, 2] - a[2, 0]) / s]
        else:
            s = 2.0 * np.sqrt(max(1.0 + a[2, 2] - a[0, 0] - a[1, 1], 0.0))
            q[i] = [(a[0, 2] + a[2, 0]) / s, (a[1, 2] + a[2, 1]) / s, s / 4, (a[1, 0] - a[0, 1]) / s]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    order = [3, 0, 1, 2]  # decide the sign by w first, then x, y, z
    for i in range(q.shape[0]):
        for j in order:
            if q[i, j] != 0.0:
                if q[i, j] < 0:
                    q[i] = -q[i]
                break
    return q.reshape(R.shape[:-2] + (4,))


def pose_matrix(rotation, translation) -> np.ndarray:
    """4x4 homogeneous transforms from rotations (..., 3, 3) and translations (..., 3)."""
    rotation = np.asarray(rotation, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    T = np.zeros(rotation.shape[:-2] + (4, 4))
    T[..., :3, :3] = rotation
    T[..., :3, 3] = translation
    T[..., 3, 3] = 1.0
    return T


def read_tum(path, with_lines=False):
    """Read a TUM trajectory file.

    Blank lines and lines starting with ``#`` are skipped.  Quaternions are normalised after checking
    that their norm is within :data:`QUATERNION_NORM_TOLERANCE` of 1.

    Returns
    -------
    timestamps : float64 array, shape (N,), seconds as written in the file.
    T_wc : float64 array, shape (N, 4, 4), camera-to-world poses (metres).
    lines : int64 array, shape (N,), 1-based line numbers of the poses; only if ``with_lines``.

    Raises
    ------
    InputError
        naming the file and line of a malformed line (wrong field count, non-numbers, non-finite
        values, a non-unit quaternion), or a missing file.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file") from None
    stamps, rows, numbers = [], [], []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = stripped.split()
        if len(fields) != 8:
            raise InputError(f"{where(path, number)}: expected 8 fields 't tx ty tz qx qy qz qw', "
                             f"got {len(fields)}")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise InputError(f"{where(path, number)}: fields must be numbers, got {stripped!r}") from None
        if not all(np.isfinite(values)):
            raise InputError(f"{where(path, number)}: fields must be finite, got {stripped!r}")
        norm = float(np.linalg.norm(values[4:]))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise InputError(f"{where(path, number)}: quaternion (qx qy qz qw) must have unit norm, "
                             f"its norm is {norm:.6g}")
        stamps.append(values[0])
        rows.append(values[1:])
        numbers.append(number)
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 7)
    out = (np.asarray(stamps, dtype=np.float64), pose_matrix(quat_to_rot(rows[:, 3:]), rows[:, :3]))
    return out + (np.asarray(numbers, dtype=np.int64),) if with_lines else out


def format_tum(timestamps, poses, orbslam=True, fixed=False, header=None) -> str:
    """TUM trajectory text, one ``t tx ty tz qx qy qz qw`` line per pose.

    Parameters
    ----------
    timestamps : array_like, shape (N,), seconds.
    poses : array_like, shape (N, 4, 4), ``T_wc`` camera-to-world transforms (metres).
    orbslam : bool
        True: as ORB-SLAM2's ``SaveKeyFrameTrajectoryTUM`` streams it: the timestamp with
        ``setprecision(6)``, the float32 pose numbers with ``setprecision(7)``; printed as ``%.6g`` and
        ``%.7g`` (6 and 7 significant digits).  False: full precision, ``%.9f`` (nanoseconds and
        nanometres), as ground truth files.
    fixed : bool
        With ``orbslam``: the stream is in ``std::fixed`` mode, as in ORB-SLAM2's source, which makes
        the precisions decimals: ``%.6f`` and ``%.7f``.
    header : str or None
        A comment line (without ``#``) written first.
    """
    timestamps = np.asarray(timestamps, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != (timestamps.shape[0], 4, 4):
        raise ValueError(f"poses must have shape ({timestamps.shape[0]}, 4, 4), got {poses.shape}")
    quats = rot_to_quat(poses[:, :3, :3]) if len(poses) else np.zeros((0, 4))
    lines = [f"# {header}"] if header else []
    for t, T, q in zip(timestamps, poses, quats):
        numbers = np.concatenate([T[:3, 3], q])
        if orbslam:
            # ORB-SLAM2 holds poses as float32 (cv::Mat CV_32F); the stream promotes them to double.
            numbers = numbers.astype(np.float32).astype(np.float64)
            tf, nf = ("%.6f", "%.7f") if fixed else ("%.6g", "%.7g")
        else:
            tf = nf = "%.9f"
            numbers = np.round(numbers, 9)
        numbers = numbers + 0.0  # no "-0" from negative zeros
        lines.append(" ".join([tf % t] + [nf % v for v in numbers]))
    return "".join(line + "\n" for line in lines)
