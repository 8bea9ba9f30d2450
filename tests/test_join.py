"""Tests of the TUM trajectory format (octotune.trajectory) and the keyframe join (octotune.join)."""

import numpy as np
import pytest

from octotune import join, synth
from octotune.cli import main
from octotune.errors import InputError
from octotune.trajectory import format_tum, pose_matrix, quat_to_rot, read_tum, rot_to_quat

START_NS = 31_415_926_535        # 31.4 s into a recording: 6 significant digits resolve 0.1 ms
INTERVAL_NS = 66_666_667


def make_dataset(root, n_images=10, keyframe_images=(0, 3, 7), right_missing=(), extra_lines=()):
    """A data set directory with empty image files and an ORB-SLAM2-style keyframe trajectory."""
    stamps_ns = START_NS + INTERVAL_NS * np.arange(n_images)
    for side in ("left", "right"):
        (root / side).mkdir(parents=True)
        for i, t in enumerate(stamps_ns):
            if not (side == "right" and i in right_missing):
                (root / side / f"{t}.png").write_bytes(b"")
    angles = np.linspace(0, 1, len(keyframe_images))
    poses = pose_matrix(quat_to_rot(np.column_stack([0 * angles, np.sin(angles / 2), 0 * angles,
                                                     np.cos(angles / 2)])),
                        np.column_stack([angles, -0.1 * angles, 2 * angles]))
    text = format_tum(stamps_ns[list(keyframe_images)] / 1e9, poses, orbslam=True)
    (root / "KeyFrameTrajectory.txt").write_text(text + "".join(extra_lines))
    return stamps_ns, poses


def test_quaternions_are_hamilton_xyzw():
    # 90 degrees about z: x -> y under the Hamilton convention
    q = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    np.testing.assert_allclose(quat_to_rot(q) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    rng = np.random.default_rng(0)
    qs = rng.normal(size=(200, 4))
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    R = quat_to_rot(qs)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    back = rot_to_quat(R)
    assert np.all(back[:, 3] >= 0)
    np.testing.assert_allclose(back, qs * np.sign(qs[:, 3:]), atol=1e-12)   # same rotation, sign fixed
    # a 180-degree turn (w = 0) also round-trips
    np.testing.assert_allclose(rot_to_quat(np.diag([1.0, -1.0, -1.0])), [1, 0, 0, 0], atol=1e-15)


def test_format_tum_matches_cpp_stream_precision():
    T = pose_matrix(np.eye(3), [0.1234567891, -2.0, 1e-5])
    line = format_tum([45.12345678], T[None]).strip()
    # std::setprecision(6) on the double timestamp, setprecision(7) on float32 pose numbers
    assert line == "45.1235 0.1234568 -2 1e-05 0 0 0 1"
    fixed = format_tum([45.12345678], T[None], fixed=True).strip()
    assert fixed == "45.123457 0.1234568 -2.0000000 0.0000100 0.0000000 0.0000000 0.0000000 1.0000000"
    full = format_tum([45.12345678], T[None], orbslam=False, header="gt").splitlines()
    assert full[0] == "# gt" and full[1].split()[:2] == ["45.123456780", "0.123456789"]


def test_read_tum_round_trip_and_comments(tmp_path):
    rng = np.random.default_rng(1)
    q = rng.normal(size=(5, 4))
    poses = pose_matrix(quat_to_rot(q), rng.normal(size=(5, 3)))
    stamps = 10 + np.arange(5) / 15
    path = tmp_path / "traj.txt"
    path.write_text("# header\n\n" + format_tum(stamps, poses, orbslam=False) + "   \n")
    t, T, lines = read_tum(path, with_lines=True)
    np.testing.assert_allclose(t, stamps, atol=1e-9)
    np.testing.assert_allclose(T, poses, atol=1e-8)
    assert list(lines) == [3, 4, 5, 6, 7]


@pytest.mark.parametrize("line, message", [
    ("1.0 0 0 0 0 0 0", "expected 8 fields"),
    ("1.0 0 0 0 0 0 0 1 5", "expected 8 fields"),
    ("1.0 0 0 zero 0 0 0 1", "must be numbers"),
    ("1.0 0 0 nan 0 0 0 1", "finite"),
    ("1.0 0 0 0 0 0 0 0.9", "unit norm"),
])
def test_read_tum_rejects_malformed_lines(tmp_path, line, message):
    path = tmp_path / "traj.txt"
    path.write_text("# t tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n" + line + "\n")
    with pytest.raises(InputError, match=message) as err:
        read_tum(path)
    assert f"{path}:3" in str(err.value)


def test_join_on_six_significant_digit_timestamps(tmp_path):
    stamps_ns, poses = make_dataset(tmp_path, keyframe_images=(0, 3, 4, 9))
    text = (tmp_path / "KeyFrameTrajectory.txt").read_text()
    assert text.split()[0] == "31.4159"        # 6 significant digits: 26.5 microseconds off
    df = join.join_keyframes(tmp_path)
    assert list(df.columns) == list(join.COLUMNS)
    assert df["index"].tolist() == [0, 1, 2, 3]
    assert df["image_ns"].tolist() == [int(stamps_ns[i]) for i in (0, 3, 4, 9)]
    assert df["left"].tolist() == [f"left/{stamps_ns[i]}.png" for i in (0, 3, 4, 9)]
    assert df["right"].tolist() == [f"right/{stamps_ns[i]}.png" for i in (0, 3, 4, 9)]
    assert df["timestamp"].tolist()[0] == 31.4159
    assert [df[c].dtype for c in ("index", "timestamp", "image_ns")] == [np.int64, np.float64, np.int64]
    T = join.poses(df)
    assert T.shape == (4, 4, 4)
    np.testing.assert_allclose(T, poses, atol=1e-6)       # 7 printed digits
    assert all(len(v) == 16 and isinstance(v[0], float) for v in df["T_wc"])


def test_join_errors_name_file_and_line(tmp_path):
    traj = "KeyFrameTrajectory.txt"
    # a keyframe after the last image (images 0..9), farther than half an interval
    root = tmp_path / "far"
    make_dataset(root, extra_lines=[f"{(START_NS + 12 * INTERVAL_NS) / 1e9:.6g} 0 0 0 0 0 0 1\n"])
    with pytest.raises(InputError, match="no left image within 0.0333333 s") as err:
        join.join_keyframes(root)
    assert f"{root / traj}:4" in str(err.value)
    # ... which a wide enough tolerance accepts
    assert join.join_keyframes(root, tolerance=0.25)["image_ns"].iloc[-1] == START_NS + 9 * INTERVAL_NS
    # a keyframe between two images, with a tolerance below half the interval
    root = tmp_path / "between"
    make_dataset(root, extra_lines=[f"{(START_NS + 8.5 * INTERVAL_NS) / 1e9:.6g} 0 0 0 0 0 0 1\n"])
    with pytest.raises(InputError, match="no left image within 0.02 s"):
        join.join_keyframes(root, tolerance=0.02)
    # two keyframes on one image
    root = tmp_path / "twice"
    make_dataset(root, keyframe_images=(0, 3, 3))
    with pytest.raises(InputError, match="already matched by the keyframe on line 2") as err:
        join.join_keyframes(root)
    assert f"{root / traj}:3" in str(err.value)
    # a missing right image
    root = tmp_path / "right"
    make_dataset(root, right_missing=(7,))
    with pytest.raises(InputError, match="missing right image") as err:
        join.join_keyframes(root)
    assert f"{root / traj}:3" in str(err.value) and str(START_NS + 7 * INTERVAL_NS) in str(err.value)
    # a malformed trajectory line
    root = tmp_path / "bad"
    make_dataset(root, extra_lines=["12.5 1 2 3\n"])
    with pytest.raises(InputError, match=f"{root / traj}:4: expected 8 fields"):
        join.join_keyframes(root)
    # no images at all
    root = tmp_path / "empty"
    make_dataset(root, n_images=0, keyframe_images=())
    (root / traj).write_text("31.4159 0 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match="no images"):
        join.join_keyframes(root)
    # an image whose name is no timestamp; a trajectory without poses
    root = tmp_path / "names"
    make_dataset(root)
    (root / "left" / "frame_01.png").write_bytes(b"")
    with pytest.raises(InputError, match="frame_01.png"):
        join.join_keyframes(root)
    (root / "left" / "frame_01.png").unlink()
    (root / traj).write_text("# nothing\n")
    with pytest.raises(InputError, match="no keyframe poses"):
        join.join_keyframes(root)


def test_parquet_round_trip_is_deterministic(tmp_path):
    make_dataset(tmp_path / "ds")
    df = join.join_keyframes(tmp_path / "ds")
    join.write_keyframes(df, tmp_path / "a.parquet")
    join.write_keyframes(join.join_keyframes(tmp_path / "ds"), tmp_path / "b.parquet")
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    back = join.read_keyframes(tmp_path / "a.parquet")
    assert back["left"].tolist() == df["left"].tolist()
    assert back["image_ns"].tolist() == df["image_ns"].tolist()
    np.testing.assert_array_equal(join.poses(back), join.poses(df))
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []   # no temporaries
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(InputError, match="junk.parquet"):
        join.read_keyframes(tmp_path / "junk.parquet")


def test_join_of_a_rendered_dataset_finds_the_true_frames(tmp_path):
    out = tmp_path / "ds"
    synth.render_dataset(out, "building", "voronoi", "O", 5, width=64, height=36, frames=9, keyframes=4,
                         slam_drift=0.0, slam_jitter=0.0)
    df = join.join_keyframes(out)
    gt_t, gt_T = read_tum(out / "groundtruth.txt")
    frames = [int(np.argmin(np.abs(gt_t - ns / 1e9))) for ns in df["image_ns"]]
    assert frames[0] == 0 and len(set(frames)) == 4
    assert np.allclose(gt_t[frames], df["image_ns"].to_numpy() / 1e9, atol=1e-9, rtol=0)
    np.testing.assert_allclose(join.poses(df), gt_T[frames], atol=2e-6)
    assert all((out / p).is_file() for p in list(df["left"]) + list(df["right"]))


def test_cli_join(tmp_path, capsys):
    make_dataset(tmp_path / "ds")
    out = tmp_path / "kf.parquet"
    assert main(["join", str(tmp_path / "ds"), "-o", str(out), "--tolerance", "0.01"]) == 0
    assert len(join.read_keyframes(out)) == 3 and "3 keyframes" in capsys.readouterr().out
    assert main(["join", str(tmp_path / "missing"), "-o", str(out)]) == 2
    assert "KeyFrameTrajectory.txt: no such file" in capsys.readouterr().err
