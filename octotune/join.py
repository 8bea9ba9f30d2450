"""The keyframe pose join: each ORB-SLAM2 keyframe pose gets its stereo image pair.

ORB-SLAM2 writes keyframe timestamps with few digits (6 significant digits in DESIGN.md's format), so a
keyframe is matched to the left image whose file-name timestamp (integer nanoseconds) is nearest, within
a tolerance.  The result is the keyframes table of the pipeline:

=========  ========  ============================================================
column     dtype     meaning
=========  ========  ============================================================
index      int64     0..K-1, the keyframe's position in ``KeyFrameTrajectory.txt``
timestamp  float64   seconds, as written in the trajectory file
image_ns   int64     the matched image's timestamp, nanoseconds (its file name)
left       str       ``left/<image_ns>.png``, relative to the data set directory
right      str       ``right/<image_ns>.png``
T_wc       list      16 float64, row-major 4x4 camera-to-world pose (metres)
=========  ========  ============================================================
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .errors import InputError, where
from .fileio import write_parquet
from .trajectory import read_tum

TRAJECTORY = "KeyFrameTrajectory.txt"
COLUMNS = ("index", "timestamp", "image_ns", "left", "right", "T_wc")
#: Default tolerance when a data set has a single image (no frame interval to take half of), seconds.
SINGLE_IMAGE_TOLERANCE = 1e-3

SCHEMA = pa.schema([("index", pa.int64()), ("timestamp", pa.float64()), ("image_ns", pa.int64()),
                    ("left", pa.string()), ("right", pa.string()), ("T_wc", pa.list_(pa.float64()))])


def image_timestamps(directory) -> np.ndarray:
    """Sorted int64 nanosecond timestamps of the ``<t_ns>.png`` images in ``directory``.

    Files other than ``*.png`` are ignored; a ``.png`` whose name is not an integer is an error.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"{directory}: no such image directory")
    stamps = []
    for path in directory.glob("*.png"):
        if not path.stem.isdigit():
            raise InputError(f"{path}: image names must be integer nanosecond timestamps, got '{path.name}'")
        stamps.append(int(path.stem))
    return np.sort(np.asarray(stamps, dtype=np.int64))


def join_keyframes(dataset_dir, tolerance=None) -> pd.DataFrame:
    """Match each keyframe of ``<dataset_dir>/KeyFrameTrajectory.txt`` to its stereo image pair.

    Parameters
    ----------
    dataset_dir : path of a data set (layout of DESIGN.md).
    tolerance : float or None
        Largest accepted |keyframe time - image time|, seconds.  Default: half the median interval of
        the left images (``SINGLE_IMAGE_TOLERANCE`` if there is only one).

    Returns
    -------
    DataFrame with the columns of the module docstring, one row per keyframe in file order.

    Raises
    ------
    InputError
        naming the file and line: a malformed trajectory line, no keyframes, no images, a keyframe
        with no left image within the tolerance, two keyframes on one image, a missing right image.
    """
    root = Path(dataset_dir)
    trajectory = root / TRAJECTORY
    stamps, T_wc, lines = read_tum(trajectory, with_lines=True)
    if len(stamps) == 0:
        raise InputError(f"{trajectory}: no keyframe poses")
    images = image_timestamps(root / "left")
    if len(images) == 0:
        raise InputError(f"{root / 'left'}: no images (expected left/<t_ns>.png)")
    if tolerance is None:
        tolerance = 0.5 * float(np.median(np.diff(images))) / 1e9 if len(images) > 1 else SINGLE_IMAGE_TOLERANCE
    elif not tolerance >= 0:
        raise InputError(f"tolerance must be a non-negative number of seconds, got {tolerance!r}")
    image_s = images / 1e9
    after = np.clip(np.searchsorted(image_s, stamps), 0, len(images) - 1)
    before = np.clip(after - 1, 0, len(images) - 1)
    nearest = np.where(np.abs(image_s[before] - stamps) <= np.abs(image_s[after] - stamps), before, after)
    gap = np.abs(image_s[nearest] - stamps)
    used = {}
    rows = []
    for k, (t, i, line) in enumerate(zip(stamps, nearest, lines)):
        if gap[k] > tolerance:
            raise InputError(f"{where(trajectory, line)}: keyframe at {t:.9g} s has no left image within "
                             f"{tolerance:.6g} s (nearest: left/{images[i]}.png, {gap[k]:.6g} s away)")
        if i in used:
            raise InputError(f"{where(trajectory, line)}: keyframe at {t:.9g} s matches left/{images[i]}.png, "
                             f"already matched by the keyframe on line {used[i]}")
        used[i] = line
        left, right = f"left/{images[i]}.png", f"right/{images[i]}.png"
        if not (root / right).is_file():
            raise InputError(f"{where(trajectory, line)}: keyframe at {t:.9g} s: missing right image "
                             f"{root / right}")
        rows.append((k, float(t), int(images[i]), left, right, [float(v) for v in T_wc[k].ravel()]))
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    return df.astype({"index": "int64", "timestamp": "float64", "image_ns": "int64"})


def write_keyframes(df: pd.DataFrame, path) -> None:
    """Write the keyframes table as Parquet, atomically and byte-for-byte reproducibly.

    No pandas metadata or index is stored; compression is fixed (zstd level 3)."""
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"keyframes table lacks columns {missing}")
    table = pa.table({c: pa.array(df[c].tolist(), type=SCHEMA.field(c).type) for c in COLUMNS}, schema=SCHEMA)
    write_parquet(table, path)


def read_keyframes(path) -> pd.DataFrame:
    """Read a keyframes table written by :func:`write_keyframes` (``T_wc`` as lists of 16 floats)."""
    path = Path(path)
    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (pa.ArrowException, OSError) as exc:
        raise InputError(f"{path}: not a Parquet keyframes table: {exc}") from None
    missing = [c for c in COLUMNS if c not in table.column_names]
    if missing:
        raise InputError(f"{path}: missing columns {missing}")
    df = table.select(list(COLUMNS)).to_pandas()
    df["T_wc"] = [list(map(float, v)) for v in df["T_wc"]]
    bad = [i for i, v in enumerate(df["T_wc"]) if len(v) != 16]
    if bad:
        raise InputError(f"{path}: row {bad[0]}: 'T_wc' must hold 16 numbers")
    return df


def poses(df: pd.DataFrame) -> np.ndarray:
    """The ``T_wc`` column as a float64 array of shape (K, 4, 4)."""
    return np.asarray(df["T_wc"].tolist(), dtype=np.float64).reshape(-1, 4, 4)


# Command line: octotune join DATASET -o keyframes.parquet [--tolerance S]

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dataset", metavar="DATASET", help="data set directory")
    parser.add_argument("-o", "--output", required=True, help="keyframes table to write (.parquet)")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="largest keyframe-to-image time difference, s (default: half the median "
                             "frame interval)")


def run(args) -> int:
    df = join_keyframes(args.dataset, tolerance=args.tolerance)
    write_keyframes(df, args.output)
    print(f"{args.output}: {len(df)} keyframes")
    return 0
