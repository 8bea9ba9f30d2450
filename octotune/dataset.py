"""The data set description ``dataset.yaml``: camera, scene labels, ground plane and boxes.

All geometry is in the world frame, which is the first keyframe's camera frame (ORB-SLAM's convention:
x right, y down, z forward, metres).  A box is ``center`` (3,), ``size`` (3,) edge lengths along its own
axes, and ``rotation`` (3, 3), the world-from-box rotation.  The ground plane is ``n . x + offset = 0``
with the unit normal ``n`` pointing up (out of the ground).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import InputError

#: The ZED HD720 factory calibration of the paper's camera.
ZED_HD720 = {"width": 1280, "height": 720, "fx": 674.3122559, "fy": 674.3122559,
             "cx": 626.4658813, "cy": 357.8331604, "baseline": 0.1196763}


@dataclass(frozen=True)
class Camera:
    """A rectified stereo pair: pixel size, intrinsics in pixels, baseline in metres."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    baseline: float

    def scaled(self, width: int, height: int) -> "Camera":
        """The same camera resampled to ``width`` x ``height`` pixels (pixel-centre convention)."""
        sx, sy = width / self.width, height / self.height
        return Camera(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                      (self.cy + 0.5) * sy - 0.5, self.baseline)

    def reprojection_matrix(self) -> np.ndarray:
        """The 4x4 ``Q`` matrix of ``cv2.stereoRectify`` for this pair (same cx in both images).

        ``[x, y, d, 1] @ Q.T = W [X, Y, Z, 1]`` with the disparity ``d`` in pixels.
        """
        if not self.baseline > 0:
            raise InputError(f"camera baseline must be positive, got {self.baseline!r}")
        return np.array([[1.0, 0.0, 0.0, -self.cx],
                         [0.0, 1.0, 0.0, -self.cy],
                         [0.0, 0.0, 0.0, self.fx],
                         [0.0, 0.0, 1.0 / self.baseline, 0.0]])

    def as_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy, "baseline": self.baseline}


@dataclass(frozen=True)
class Box:
    """A cuboid: ``center`` (3,) m, ``size`` (3,) m, ``rotation`` (3, 3) world_from_box."""

    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray

    def as_dict(self) -> dict:
        return {"center": [float(v) for v in self.center], "size": [float(v) for v in self.size],
                "rotation": [[float(v) for v in row] for row in self.rotation]}


@dataclass(frozen=True)
class Ground:
    """The ground plane ``normal . x + offset = 0``; ``normal`` is a unit vector pointing up."""

    normal: np.ndarray
    offset: float

    def as_dict(self) -> dict:
        return {"normal": [float(v) for v in self.normal], "offset": float(self.offset)}


@dataclass(frozen=True)
class DatasetInfo:
    """Everything ``dataset.yaml`` says about one recording."""

    name: str
    environment: str
    texture: str
    layout: str
    camera: Camera
    ground: Ground
    boxes: tuple
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        out = {"name": self.name, "environment": self.environment, "texture": self.texture,
               "layout": self.layout, "camera": self.camera.as_dict(), "ground": self.ground.as_dict(),
               "boxes": [b.as_dict() for b in self.boxes]}
        out.update(self.extra)
        return out


def _vector(value, n, key, path):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{path}: '{key}' must be a list of {n} numbers, got {value!r}") from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{path}: '{key}' must be a list of {n} finite numbers, got {value!r}")
    return arr


def parse_dataset(doc: dict, path="dataset.yaml") -> DatasetInfo:
    """Validate a parsed ``dataset.yaml`` document; errors name the file and the key."""
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a mapping at the top level")
    for key in ("name", "camera", "ground", "boxes"):
        if key not in doc:
            raise InputError(f"{path}: missing key '{key}'")
    cam = doc["camera"]
    if not isinstance(cam, dict):
        raise InputError(f"{path}: 'camera' must be a mapping")
    for key in ZED_HD720:
        if key not in cam:
            raise InputError(f"{path}: missing key 'camera.{key}'")
    try:
        camera = Camera(int(cam["width"]), int(cam["height"]), float(cam["fx"]), float(cam["fy"]),
                        float(cam["cx"]), float(cam["cy"]), float(cam["baseline"]))
    except (TypeError, ValueError):
        raise InputError(f"{path}: 'camera' values must be numbers, got {cam!r}") from None
    if camera.width <= 0 or camera.height <= 0 or camera.fx <= 0 or camera.fy <= 0:
        raise InputError(f"{path}: 'camera' width, height, fx and fy must be positive")
    if not camera.baseline > 0:
        raise InputError(f"{path}: 'camera.baseline' must be positive, got {cam['baseline']!r}")
    ground_doc = doc["ground"]
    if not isinstance(ground_doc, dict) or "normal" not in ground_doc or "offset" not in ground_doc:
        raise InputError(f"{path}: 'ground' must have 'normal' and 'offset'")
    normal = _vector(ground_doc["normal"], 3, "ground.normal", path)
    norm = np.linalg.norm(normal)
    if not abs(norm - 1.0) < 1e-6:
        raise InputError(f"{path}: 'ground.normal' must be a unit vector, its length is {norm:.6g}")
    try:
        offset = float(ground_doc["offset"])
    except (TypeError, ValueError):
        raise InputError(f"{path}: 'ground.offset' must be a number") from None
    boxes_doc = doc["boxes"]
    if not isinstance(boxes_doc, list) or not boxes_doc:
        raise InputError(f"{path}: 'boxes' must be a non-empty list of boxes")
    boxes = []
    for i, b in enumerate(boxes_doc):
        if not isinstance(b, dict):
            raise InputError(f"{path}: 'boxes[{i}]' must be a mapping")
        for key in ("center", "size"):
            if key not in b:
                raise InputError(f"{path}: missing key 'boxes[{i}].{key}'")
        center = _vector(b["center"], 3, f"boxes[{i}].center", path)
        size = _vector(b["size"], 3, f"boxes[{i}].size", path)
        if np.any(size <= 0):
            raise InputError(f"{path}: 'boxes[{i}].size' must be positive, got {b['size']!r}")
        rot = np.asarray(b.get("rotation", np.eye(3)), dtype=float)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) \
                or np.linalg.det(rot) < 0:
            raise InputError(f"{path}: 'boxes[{i}].rotation' must be a 3x3 rotation matrix")
        boxes.append(Box(center, size, rot))
    known = {"name", "environment", "texture", "layout", "camera", "ground", "boxes"}
    extra = {k: v for k, v in doc.items() if k not in known}
    return DatasetInfo(str(doc["name"]), str(doc.get("environment", "")), str(doc.get("texture", "")),
                       str(doc.get("layout", "")), camera, Ground(normal, offset), tuple(boxes), extra)


def load_dataset(path) -> DatasetInfo:
    """Read ``dataset.yaml`` (or the data set directory holding it)."""
    path = Path(path)
    if path.is_dir():
        path = path / "dataset.yaml"
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML: {exc}") from None
    return parse_dataset(doc, path)


def dump_dataset(info: DatasetInfo) -> str:
    """The YAML text of ``dataset.yaml`` (deterministic key order)."""
    return yaml.safe_dump(info.as_dict(), sort_keys=False, default_flow_style=None, width=200)
