"""7-Scenes converter on 10 real redkitchen seq-01 frames: poses, depth, timestamps, intrinsics, bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from converters.sevenscenes.convert import SevenScenesOptions, convert_sevenscenes, frame_time_ns
from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.messages import decode_calibration, decode_depth, decode_pose
from data_schemas.reader import McapFile
from data_schemas.transforms import orthonormalize, quat_to_matrix
from scenevggt.cli import main
from scenevggt.errors import InputError

FIXTURE = "sevenscenes_redkitchen_seq01_first10"


@pytest.fixture(scope="module")
def converted(tmp_path_factory, fixtures_dir):
    out = tmp_path_factory.mktemp("7s") / "kitchen.mcap"
    report = convert_sevenscenes(fixtures_dir / FIXTURE / "seq-01", out)
    return out, report


@pytest.fixture
def scene(tmp_path, fixtures_dir) -> Path:
    dst = tmp_path / "redkitchen"
    shutil.copytree(fixtures_dir / FIXTURE, dst)
    return dst


def test_frame_times_are_synthesised_at_30_hz():
    assert [frame_time_ns(i) for i in (0, 1, 2, 3, 30)] == [0, 33_333_333, 66_666_667, 100_000_000, 1_000_000_000]


def test_converted_file(converted, fixtures_dir, assert_valid_mcap):
    out, report = converted
    assert_valid_mcap(out)
    assert (report.frames, report.pairs) == (10, 10)
    f = McapFile(out)
    counts = {t: s.count for t, s in f.scan().topics.items()}
    assert counts[T.COLOR_IMAGE] == counts[T.DEPTH_IMAGE] == counts[T.GT_POSE] == counts[T.GT_TF] == 10
    meta = f.metadata()["recording"]
    assert meta[M.TIME_SOURCE] == "synthesised" and "30 Hz" in meta[M.TIME_SYNTHESIS]
    assert meta[M.DEPTH_UNITS] == "millimetres" and meta[M.DEPTH_ENCODING] == "16UC1"
    assert meta[M.DEPTH_INVALID] == "0" and meta[M.SOURCE_FORMAT] == "7scenes"
    colours = list(f.messages([T.COLOR_IMAGE]))
    assert [m.log_time_ns for m in colours] == [frame_time_ns(i) for i in range(10)]
    for i, m in enumerate(colours):
        jpg = fixtures_dir / FIXTURE / f"seq-01/frame-{i:06d}.color.jpg"
        assert m.message.data == jpg.read_bytes() and m.message.format == "jpeg"


def test_poses_round_trip_after_orthonormalisation(converted, fixtures_dir):
    out, _ = converted
    poses = list(McapFile(out).messages([T.GT_POSE]))
    gt_tum = np.loadtxt(fixtures_dir / "sevenscenes_seq01_gt_tum_mast3rslam/redkitchen.txt")[:10]
    for i, msg in enumerate(poses):
        raw = np.loadtxt(fixtures_dir / FIXTURE / f"seq-01/frame-{i:06d}.pose.txt")
        got = decode_pose(msg.message)
        R = got[:3, :3]
        assert np.abs(R.T @ R - np.eye(3)).max() < 1e-9
        assert np.abs(raw[:3, :3].T @ raw[:3, :3] - np.eye(3)).max() > 1e-5  # the input really was skewed
        np.testing.assert_allclose(R, orthonormalize(raw[:3, :3]), atol=1e-9)
        np.testing.assert_allclose(got[:3, 3], raw[:3, 3], atol=1e-12)
        # the published TUM-format GT of the same frames (MASt3R-SLAM) agrees
        np.testing.assert_allclose(got[:3, 3], gt_tum[i, 1:4], atol=1e-6)
        assert np.abs(R - quat_to_matrix(gt_tum[i, 4:8])).max() < 1e-4


def test_depth_is_millimetres_with_invalid_zero(converted, fixtures_dir):
    out, _ = converted
    depths = list(McapFile(out).messages([T.DEPTH_IMAGE]))
    for i, msg in enumerate(depths):
        raw = cv2.imread(str(fixtures_dir / FIXTURE / f"seq-01/frame-{i:06d}.depth.png"), cv2.IMREAD_UNCHANGED)
        assert msg.message.encoding == "16UC1"
        stored = np.frombuffer(msg.message.data, "<u2").reshape(480, 640)
        np.testing.assert_array_equal(stored, raw)
        metres = decode_depth(msg.message)
        np.testing.assert_array_equal(np.isnan(metres), raw == 0)
        np.testing.assert_allclose(metres[raw > 0], raw[raw > 0] / 1000.0, rtol=1e-6)


def test_65535_becomes_invalid(scene, tmp_path, assert_valid_mcap):
    png = scene / "seq-01/frame-000003.depth.png"
    raw = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    raw[:10, :] = 65535
    cv2.imwrite(str(png), raw)
    out = tmp_path / "o.mcap"
    convert_sevenscenes(scene, out, SevenScenesOptions(sequence="1"))
    assert_valid_mcap(out)
    frames = list(FrameSource(out))
    assert len(frames) == 10
    depth = frames[3].depth
    assert np.isnan(depth[:10]).all()
    stored = np.frombuffer(list(McapFile(out).messages([T.DEPTH_IMAGE]))[3].message.data, "<u2").reshape(480, 640)
    assert (stored[:10] == 0).all() and stored.max() < 65535
    assert frames[0].depth_timestamp_ns == frames[0].timestamp_ns == 0


@pytest.mark.parametrize("spec", ["500,501,319.5,239.5", "FILE"])
def test_intrinsics_option(scene, tmp_path, spec, capsys):
    if spec == "FILE":
        (tmp_path / "K.txt").write_text("500 0 319.5\n0 501 239.5\n0 0 1\n")
        spec = str(tmp_path / "K.txt")
    out = tmp_path / "o.mcap"
    assert main(["convert", "7scenes", str(scene), "--sequence", "seq-01", "-o", str(out), "--intrinsics", spec]) == 0
    assert "frames 10" in capsys.readouterr().out
    f = McapFile(out)
    intr = decode_calibration(next(f.messages([T.COLOR_CALIBRATION])).message)
    assert (intr.fx, intr.fy, intr.cx, intr.cy, intr.width, intr.height) == (500, 501, 319.5, 239.5, 640, 480)
    assert f.metadata()["recording"][M.CAMERA_MODEL] == "user"


def test_default_intrinsics(converted):
    intr = decode_calibration(next(McapFile(converted[0]).messages([T.COLOR_CALIBRATION])).message)
    assert (intr.fx, intr.fy, intr.cx, intr.cy) == (585.0, 585.0, 320.0, 240.0)


def fails(capsys, argv: list[str], out: Path) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert not out.exists()
    return lines[0]


def test_scene_folder_needs_a_sequence(scene, tmp_path, capsys):
    out = tmp_path / "o.mcap"
    line = fails(capsys, ["convert", "7scenes", str(scene), "-o", str(out)], out)
    assert f"{scene}: is a scene folder; choose a sequence with --sequence (seq-01)" in line
    line = fails(capsys, ["convert", "7scenes", str(scene), "--sequence", "4", "-o", str(out)], out)
    assert f"{scene / 'seq-04'}: no such sequence folder (the scene has: seq-01)" in line


def test_bad_7scenes_inputs(scene, tmp_path, capsys):
    seq = scene / "seq-01"
    out = tmp_path / "o.mcap"
    argv = ["convert", "7scenes", str(seq), "-o", str(out)]
    (seq / "frame-000004.depth.png").rename(tmp_path / "moved.png")
    assert f"{seq / 'frame-000004.depth.png'}: no such file" in fails(capsys, argv, out)
    small = cv2.resize(cv2.imread(str(tmp_path / "moved.png"), cv2.IMREAD_UNCHANGED), (320, 240),
                       interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(seq / "frame-000004.depth.png"), small)
    line = fails(capsys, argv, out)
    assert f"{seq / 'frame-000004.depth.png'}: depth image is 320x240 but its colour image" in line
    shutil.move(tmp_path / "moved.png", seq / "frame-000004.depth.png")
    jpg = seq / "frame-000007.color.jpg"
    jpg.write_bytes(jpg.read_bytes()[:3000])
    assert f"{jpg}: corrupt or truncated JPEG" in fails(capsys, argv, out)
    jpg.unlink()
    (seq / "frame-000002.pose.txt").write_text("1 0 0\n0 1 0\n")
    assert f"{seq / 'frame-000002.pose.txt'}: expected a 4x4 pose matrix" in fails(capsys, argv, out)
    empty = tmp_path / "seq-09"
    empty.mkdir()
    line = fails(capsys, ["convert", "7scenes", str(empty), "-o", str(out)], out)
    assert f"{empty}: no frame-XXXXXX.color.png/jpg files" in line and "empty sequence" in line


def test_comma_separated_poses_read_like_whitespace_ones(tmp_path, fixtures_dir):
    from converters.sevenscenes.layout import read_pose

    src = fixtures_dir / FIXTURE / "seq-01/frame-000003.pose.txt"
    commas = tmp_path / "frame-000003.pose.txt"  # vReLoc-style: "a, b, c, d" rows
    commas.write_text("\n".join(", ".join(row.split()) for row in src.read_text().splitlines() if row.strip()) + "\n")
    assert "," in commas.read_text()
    np.testing.assert_array_equal(read_pose(commas), np.loadtxt(src))
    commas.write_text("1, 0, 0\n0, 1, 0\n")
    with pytest.raises(InputError, match="expected a 4x4 pose matrix, found shape 2x3"):
        read_pose(commas)
