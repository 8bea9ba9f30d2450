"""Tests of the synthetic data set generator (octotune.synth)."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from octotune import synth
from octotune.cli import main
from octotune.dataset import load_dataset
from octotune.errors import InputError
from octotune.trajectory import pose_matrix, read_tum

SMALL = dict(width=160, height=90, frames=6, keyframes=3)


def single_box_scene(environment="building", texture="voronoi"):
    """A make_scene scene reduced to its first target box (no other cuboids)."""
    scene = make = synth.make_scene(environment, texture, "T", seed=5)
    keep = slice(0, 1)
    return replace(scene, cuboid_center=scene.cuboid_center[keep], cuboid_half=scene.cuboid_half[keep],
                   cuboid_rotation=scene.cuboid_rotation[keep], cuboid_material=scene.cuboid_material[keep],
                   cuboid_color=scene.cuboid_color[keep], cuboid_seed=scene.cuboid_seed[keep],
                   cuboid_object=scene.cuboid_object[keep], n_targets=1)


def pixel_rays(camera, T_sc):
    """Scene-frame directions (H, W, 3) of the pixel-centre rays, scaled to unit camera z."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(float)
    d_cam = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], axis=-1)
    return d_cam @ T_sc[:3, :3].T


def test_layout_boxes_form_the_tetromino():
    for layout, cells in {"I": 4, "O": 4, "S": 4, "L": 4, "T": 4}.items():
        boxes = synth.layout_boxes(layout, yaw=0.7, cell=0.4, box_height=0.4)
        assert len(boxes) == 2
        areas = [4 * h[0] * h[1] for _, h, _ in boxes]
        assert np.isclose(sum(areas), cells * 0.16)
        # bottom faces on the ground, area centroid at the origin
        assert all(np.isclose(c[2] - h[2], 0.0) for c, h, _ in boxes)
        centroid = sum(a * c[:2] for a, (c, _, _) in zip(areas, boxes)) / sum(areas)
        assert np.allclose(centroid, 0.0, atol=1e-12)
    sizes = sorted(2 * h[0] / 0.4 for _, h, _ in synth.layout_boxes("L", 0.0))
    assert np.allclose(sizes, [1, 3])
    with pytest.raises(InputError, match="layout"):
        synth.layout_boxes("Z", 0.0)


def test_ground_depth_is_the_ray_plane_intersection():
    scene = synth.make_scene("parking", "plain", "O", seed=2)
    camera = synth.zed_camera(160, 90)
    T_sc = synth.camera_path(10, seed=2)[3]
    _, depth, ids = synth.render_linear(scene, camera, T_sc, supersample=1, with_geometry=True)
    rays = pixel_rays(camera, T_sc)
    ground = ids == synth.GROUND_ID
    assert ground.sum() > 0.3 * ground.size
    # ground z = 0: o_z + t d_z = 0, and t is the depth because the camera-frame rays have unit z
    expected = -T_sc[2, 3] / rays[..., 2]
    np.testing.assert_allclose(depth[ground], expected[ground], rtol=1e-9)
    sky = ids == synth.SKY_ID
    assert sky.any() and np.all(np.isinf(depth[sky])) and np.all(rays[..., 2][sky] > 0)


def test_box_pixels_lie_on_the_box_and_a_corner_lands_on_its_pixel():
    scene = single_box_scene()
    camera = synth.zed_camera(320, 180)
    position = np.array([0.3, -1.6, 1.6])   # above and to the side: the top face is large in view
    T_sc = pose_matrix(synth.look_at(position, [0.0, 0.0, 0.2]), position)
    _, depth, ids = synth.render_linear(scene, camera, T_sc, supersample=1, with_geometry=True)
    box = ids == synth.BOX_ID
    assert box.sum() > 500
    c, h, R = scene.cuboid_center[0], scene.cuboid_half[0], scene.cuboid_rotation[0]
    points = T_sc[:3, 3] + depth[box][:, None] * pixel_rays(camera, T_sc)[box]
    local = (points - c) @ R          # box coordinates
    ratio = np.abs(local) / h
    np.testing.assert_allclose(ratio.max(axis=1), 1.0, atol=1e-9)   # on the surface

    # the visible top corner nearest the camera, projected with the pinhole model
    corners = np.array([c + R @ (h * [sx, sy, 1.0]) for sx in (-1, 1) for sy in (-1, 1)])
    corner = corners[np.argmin(np.linalg.norm(corners - position, axis=1))]
    top_centre = c + R @ [0.0, 0.0, h[2]]

    def project(X):
        x = T_sc[:3, :3].T @ (X - T_sc[:3, 3])
        return np.array([camera.fx * x[0] / x[2] + camera.cx, camera.fy * x[1] / x[2] + camera.cy])

    uv, towards = project(corner), project(top_centre) - project(corner)
    towards /= np.linalg.norm(towards)
    inside = np.rint(uv + 2.5 * towards).astype(int)
    outside = np.rint(uv - 2.5 * towards).astype(int)
    assert ids[inside[1], inside[0]] == synth.BOX_ID
    assert ids[outside[1], outside[0]] != synth.BOX_ID
    # that inside pixel's depth is the intersection of its ray with the top face's plane
    ray = pixel_rays(camera, T_sc)[inside[1], inside[0]]
    normal = R[:, 2]
    t = normal @ (top_centre - position) / (normal @ ray)
    assert np.isclose(depth[inside[1], inside[0]], t, rtol=1e-9)


def gradient_energy(image, mask):
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float64)
    gx, gy = cv2.Sobel(grey, cv2.CV_64F, 1, 0), cv2.Sobel(grey, cv2.CV_64F, 0, 1)
    inner = cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)  # no box edges
    assert inner.sum() > 100
    return float(np.mean((gx ** 2 + gy ** 2)[inner]))


def test_voronoi_boxes_have_far_more_texture_than_plain_boxes():
    camera = synth.zed_camera(320, 180)
    T_sc = synth.camera_path(8, seed=1)[0]
    energy = {}
    for texture in synth.TEXTURES:
        scene = synth.make_scene("building", texture, "L", seed=1)
        left, right, _, ids = synth.render_pair(scene, camera, T_sc, seed=1, with_geometry=True)
        box = (ids >= synth.BOX_ID) & (ids < synth.FACADE_ID)
        energy[texture] = gradient_energy(left, box)
    # sensor noise alone (sigma ~2 DN) gives a Sobel energy of a few hundred; posters far more
    assert energy["voronoi"] > 10 * energy["plain"]


def test_right_view_is_shifted_by_the_disparity():
    """A rectified pair: a scene point at depth Z appears fx*B/Z pixels further left in the right
    image; check with the left image's Voronoi box pixels and a horizontal search."""
    scene = synth.make_scene("building", "voronoi", "I", seed=4)
    camera = synth.zed_camera(320, 180)
    T_sc = synth.camera_path(8, seed=4)[0]
    left, right, depth, ids = synth.render_pair(scene, camera, T_sc, with_geometry=True)
    box = (ids == synth.BOX_ID) | (ids == synth.BOX_ID + 1)
    v, u = np.nonzero(box)
    disparity = camera.fx * camera.baseline / depth[box]
    assert 5 < np.median(disparity) < 20
    grey_l = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY).astype(float)
    grey_r = cv2.cvtColor(right, cv2.COLOR_BGR2GRAY).astype(float)
    shift = int(np.rint(np.median(disparity)))
    errors = [np.mean(np.abs(grey_l[v, u] - grey_r[v, np.clip(u - s, 0, camera.width - 1)]))
              for s in range(0, 2 * shift + 3)]
    assert abs(int(np.argmin(errors)) - shift) <= 1


def test_sky_and_noise_and_exposure():
    scene = synth.make_scene("parking", "plain", "T", seed=3)
    camera = synth.zed_camera(160, 90)
    T_sc = synth.camera_path(8, seed=3)[0]
    left, right, _, ids = synth.render_pair(scene, camera, T_sc, seed=3, frame=0, with_geometry=True)
    left2, _ = synth.render_pair(scene, camera, T_sc, seed=3, frame=1)
    assert not np.array_equal(left, left2)                  # fresh sensor noise per frame
    assert np.abs(left.astype(int) - left2).mean() < 4      # ... but only noise
    sky = ids == synth.SKY_ID
    assert sky.sum() > 100
    # near-uniform: Sobel energy about that of the sensor noise alone (grey sigma ~1.2 DN -> ~35)
    assert gradient_energy(left, sky) < 100
    assert left[sky][:, 0].mean() > left[sky][:, 2].mean()           # blue sky (BGR)
    assert right.mean() < left.mean()                                 # slightly darker right camera


def test_keyframes_and_camera_path():
    idx = synth.choose_keyframes(120, 40, seed=7)
    assert idx[0] == 0 and len(idx) == 40 and np.all(np.diff(idx) > 0) and idx[-1] < 120
    assert 1 <= np.diff(idx).min() and np.diff(idx).max() <= 6
    assert not np.array_equal(idx, synth.choose_keyframes(120, 40, seed=8))
    with pytest.raises(InputError, match="keyframes"):
        synth.choose_keyframes(5, 6, seed=0)
    poses = synth.camera_path(60, seed=1, radius=2.96, camera_height=1.0)
    centres = poses[:, :3, 3]
    assert np.allclose(np.linalg.norm(centres[:, :2], axis=1), 2.96, atol=0.2)
    assert np.allclose(centres[:, 2], 1.0, atol=0.1)
    angle = np.unwrap(np.arctan2(centres[:, 1], centres[:, 0]))
    assert np.all(np.diff(angle) > 0)                                  # anticlockwise from above
    assert np.isclose(angle[-1] - angle[0], 4 * np.pi * 59 / 60, atol=0.1)  # two orbits
    forward = poses[:, :3, 2]
    to_centre = -centres / np.linalg.norm(centres, axis=1, keepdims=True)
    assert np.all(np.sum(forward * to_centre, axis=1) > np.cos(np.radians(25)))
    assert np.all(forward[:, 2] < 0)                                   # pitched down at the boxes


def test_dataset_files_and_geometry(tmp_path):
    out = tmp_path / "ds"
    info = synth.render_dataset(out, "building", "plain", "S", 11, slam_drift=0.0, slam_jitter=0.0, **SMALL)
    assert info.name == "building-plain-S"
    loaded = load_dataset(out)
    assert loaded.name == info.name and loaded.layout == "S" and loaded.camera == synth.zed_camera(160, 90)
    lefts = sorted(p.name for p in (out / "left").glob("*.png"))
    assert lefts == sorted(p.name for p in (out / "right").glob("*.png")) and len(lefts) == 6
    stamps_ns = np.array(sorted(int(n[:-4]) for n in lefts))
    assert 10e9 <= stamps_ns[0] < 100e9 and np.all(np.diff(stamps_ns) == synth.FRAME_INTERVAL_NS)
    image = cv2.imread(str(out / "left" / lefts[0]), cv2.IMREAD_UNCHANGED)
    assert image.shape == (90, 160, 3) and image.dtype == np.uint8

    gt_t, gt_T = read_tum(out / "groundtruth.txt")
    assert np.allclose(gt_t, stamps_ns / 1e9, atol=1e-9, rtol=0)
    assert np.allclose(gt_T[0], np.eye(4))
    n, d = loaded.ground.normal, loaded.ground.offset
    # the camera (world origin) is about camera_height above the ground
    assert 0.9 < d < 1.1
    for box in loaded.boxes:
        up = box.rotation[:, 2]
        assert np.allclose(up, n, atol=1e-9)                       # boxes stand upright on the ground
        bottom = box.center - up * box.size[2] / 2
        assert abs(n @ bottom + d) < 1e-9                           # ... with the bottom on the plane
    # the boxes' bottom centroid is the orbit centre: every camera is about 2.96 m from it
    areas = [b.size[0] * b.size[1] for b in loaded.boxes]
    centroid = sum(a * (b.center - n * b.size[2] / 2) for a, b in zip(areas, loaded.boxes)) / sum(areas)
    horizontal = gt_T[:, :3, 3] - centroid
    horizontal -= np.outer(horizontal @ n, n)
    assert np.allclose(np.linalg.norm(horizontal, axis=1), 2.96, atol=0.2)

    key_t, key_T = read_tum(out / "KeyFrameTrajectory.txt")
    lines = (out / "KeyFrameTrajectory.txt").read_text().splitlines()
    assert len(lines) == 3 and lines[0].split()[1:] == ["0", "0", "0", "0", "0", "0", "1"]
    assert all(len(line.split()[0].replace(".", "").lstrip("0")) <= 6 for line in lines)
    # without SLAM error the keyframe poses are the true poses of their frames (to float32 digits)
    frame = np.array([np.argmin(np.abs(gt_t - t)) for t in key_t])
    assert frame[0] == 0
    np.testing.assert_allclose(key_T, gt_T[frame], atol=2e-6)


def test_slam_error_grows_with_drift():
    T_sc = synth.camera_path(40, seed=3)
    exact = synth.slam_estimate(T_sc, 3, slam_drift=0.0, slam_jitter=0.0)
    truth = np.linalg.inv(T_sc[0]) @ T_sc
    np.testing.assert_allclose(exact, truth, atol=1e-12)
    drifted = synth.slam_estimate(T_sc, 3, slam_drift=0.01, slam_jitter=0.0)
    error = np.linalg.norm(drifted[:, :3, 3] - truth[:, :3, 3], axis=1)
    assert error[0] < 1e-12 and error[-1] > 0.1 and error[-1] > error[len(error) // 2] > 0
    jittered = synth.slam_estimate(T_sc, 3, slam_drift=0.0, slam_jitter=0.005)
    jitter = np.linalg.norm(jittered[1:, :3, 3] - truth[1:, :3, 3], axis=1)
    assert 0.001 < np.median(jitter) < 0.03


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    paths = [tmp_path / name for name in ("a", "b", "c")]
    for path, seed in zip(paths, (21, 21, 22)):
        synth.render_dataset(path, "parking", "voronoi", "T", seed, **SMALL)

    def contents(root):
        return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}

    a, b, c = (contents(p) for p in paths)
    assert a == b
    assert len(a) == 6 * 2 + 3
    assert a["dataset.yaml"] != c["dataset.yaml"]
    a_images = [v for k, v in sorted(a.items()) if k.startswith("left/")]
    c_images = [v for k, v in sorted(c.items()) if k.startswith("left/")]
    assert a_images[0] != c_images[0]


def test_failed_render_leaves_no_output(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(synth, "render_pair", broken)
    with pytest.raises(RuntimeError):
        synth.render_dataset(tmp_path / "ds", "building", "voronoi", "I", 0, **SMALL)
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments_raise_input_error(tmp_path):
    with pytest.raises(InputError, match="environment"):
        synth.render_dataset(tmp_path / "x", "forest", "voronoi", "I", 0, **SMALL)
    with pytest.raises(InputError, match="texture"):
        synth.render_dataset(tmp_path / "x", "building", "wood", "I", 0, **SMALL)
    with pytest.raises(InputError, match="seed"):
        synth.render_dataset(tmp_path / "x", "building", "plain", "I", -1, **SMALL)
    with pytest.raises(InputError, match="keyframes"):
        synth.render_dataset(tmp_path / "x", "building", "plain", "I", 0, width=16, height=9, frames=2,
                             keyframes=3)


def test_cli_writes_a_dataset(tmp_path, capsys):
    out = tmp_path / "cli"
    rc = main(["synth", str(out), "--environment", "parking", "--texture", "plain", "--layout", "L",
               "--seed", "3", "--width", "96", "--height", "54", "--frames", "4", "--keyframes", "2"])
    assert rc == 0
    info = load_dataset(out)
    assert (info.environment, info.texture, info.layout, info.extra["seed"]) == ("parking", "plain", "L", 3)
    assert len(list((out / "left").glob("*.png"))) == 4
    assert len(read_tum(out / "KeyFrameTrajectory.txt")[0]) == 2
    assert "parking-plain-L" in capsys.readouterr().out
    assert not list(tmp_path.glob(".cli*"))     # no temporary directory left behind
    rc = main(["synth", str(out), "--environment", "parking", "--texture", "plain", "--layout", "L",
               "--frames", "2", "--keyframes", "3", "--width", "16", "--height", "9"])
    assert rc == 2 and "keyframes" in capsys.readouterr().err
