"""TUM RGB-D converter on real fr1/xyz data: association, round trips, calibration, IMU, options."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from converters.tum.cameras import COLOR_CAMERAS, camera_from_name
from converters.tum.convert import TumOptions, convert_tum, plan_tum
from converters.tum.lists import parse_stamp_ns, read_list
from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.json_messages import decode_imu
from data_schemas.messages import decode_calibration, decode_depth, decode_frame_transforms, decode_pose
from data_schemas.reader import McapFile
from data_schemas.transforms import quat_to_matrix
from scenevggt.cli import main
from conftest import pymcap_doctor


def stamp_text(ns: int) -> str:
    return f"{ns // 10**9}.{(ns % 10**9) // 1000:06d}"


@pytest.fixture
def fr1_frames(tmp_path, fixtures_dir) -> Path:
    dst = tmp_path / "rgbd_dataset_freiburg1_xyz"
    shutil.copytree(fixtures_dir / "tum_fr1_xyz_frames", dst)
    return dst


@pytest.fixture(scope="module")
def converted(tmp_path_factory, fixtures_dir):
    out = tmp_path_factory.mktemp("tum") / "fr1.mcap"
    report = convert_tum(fixtures_dir / "tum_fr1_xyz_frames", out)
    return out, report


def test_stamps_parse_exactly():
    assert parse_stamp_ns("1305031102.175304") == 1305031102_175304000
    assert parse_stamp_ns("1305031102.1") == 1305031102_100000000
    assert parse_stamp_ns("7") == 7_000_000_000


def test_association_of_full_fr1_xyz_lists_matches_orbslam2(tmp_path, fixtures_dir):
    lists = fixtures_dir / "tum_fr1_xyz_lists"
    src = tmp_path / "rgbd_dataset_freiburg1_xyz"
    src.mkdir()
    for name in ("rgb.txt", "depth.txt", "groundtruth.txt"):
        shutil.copy(lists / name, src / name)
    for name in ("rgb.txt", "depth.txt"):  # the converter checks that listed images exist: placeholders
        for entry in read_list(src / name, ("filename",)).entries:
            (src / entry.values[0]).parent.mkdir(exist_ok=True)
            (src / entry.values[0]).touch()
    seq = plan_tum(src, TumOptions(drop_unpaired=True))
    expected = [line.split() for line in (lists / "associations_orbslam2.txt").read_text().splitlines() if line]
    assert len(expected) == 792 and seq.pairs == 792
    got = [(stamp_text(c.t_ns), stamp_text(d.t_ns)) for c, d in zip(seq.plan.color, seq.plan.depth)]
    assert got == [(e[0], e[2]) for e in expected]
    assert seq.dropped == {"colour without depth": 6, "depth without colour": 6}
    assert len(seq.plan.poses) == 3000
    kept = plan_tum(src, TumOptions())
    assert len(kept.plan.color) == 798 and len(kept.plan.depth) == 792


def test_camera_from_name():
    assert camera_from_name("freiburg1_xyz") == "fr1"
    assert camera_from_name("rgbd_dataset_freiburg3_long_office_household") == "fr3"
    assert camera_from_name("fr2_desk") == "fr2"
    assert camera_from_name("my_sequence", "") is None


def test_converted_file_is_valid_and_in_log_time_order(converted, assert_valid_mcap):
    out, report = converted
    assert_valid_mcap(out)
    doctor = " ".join(pymcap_doctor(out).stdout.split())  # rich wraps lines by terminal width
    assert "NON_MONOTONIC_LOG_TIME" not in doctor and "passed MCAP doctor checks (" in doctor
    f = McapFile(out)
    scan = f.scan()
    assert scan.error is None and scan.file_order_backwards == 0
    counts = {t: s.count for t, s in scan.topics.items()}
    assert counts == {T.COLOR_IMAGE: 3, T.DEPTH_IMAGE: 1, T.COLOR_CALIBRATION: 1, T.DEPTH_CALIBRATION: 1,
                      T.GT_POSE: 40, T.GT_TF: 40}
    assert (report.frames, report.pairs, report.dropped) == (3, 1, {})
    meta = f.metadata()["recording"]
    assert meta[M.SOURCE_FORMAT] == "tum_rgbd" and meta[M.SEQUENCE] == "freiburg1_xyz"
    assert meta[M.DEPTH_UNITS] == "metres" and meta[M.DEPTH_ENCODING] == "32FC1"
    assert meta[M.CAMERA_MODEL] == "tum_fr1" and meta[M.TIME_SOURCE] == "recorded"
    assert M.missing_keys(meta) == []


def test_colour_bytes_and_depth_round_trip(converted, fixtures_dir):
    out, _ = converted
    src = fixtures_dir / "tum_fr1_xyz_frames"
    f = McapFile(out)
    colours = list(f.messages([T.COLOR_IMAGE]))
    rgb_entries = read_list(src / "rgb.txt", ("filename",)).entries
    assert [m.log_time_ns for m in colours] == [e.stamp_ns for e in rgb_entries]
    for m, e in zip(colours, rgb_entries):
        assert m.message.data == (src / e.values[0]).read_bytes()  # passed through, not re-encoded
        assert m.message.format == "png" and m.message.timestamp.ToNanoseconds() == m.log_time_ns
    [depth] = list(f.messages([T.DEPTH_IMAGE]))
    raw = cv2.imread(str(src / "depth/1305031102.226738.png"), cv2.IMREAD_UNCHANGED)
    assert depth.log_time_ns == parse_stamp_ns("1305031102.226738")
    assert depth.message.encoding == "32FC1"
    metres = decode_depth(depth.message)
    valid = raw > 0
    np.testing.assert_array_equal(np.isnan(metres), ~valid)
    assert np.abs(metres[valid] - raw[valid] / 5000.0).max() < 1e-6
    depth_meta = {c.topic: c.metadata for c in f.channels()}[T.DEPTH_IMAGE]
    assert depth_meta["units"] == "metres"


def test_groundtruth_round_trips(converted, fixtures_dir):
    out, _ = converted
    gt = read_list(fixtures_dir / "tum_fr1_xyz_frames/groundtruth.txt", ("tx", "ty", "tz", "qx", "qy", "qz", "qw"))
    f = McapFile(out)
    poses = list(f.messages([T.GT_POSE]))
    tfs = list(f.messages([T.GT_TF]))
    assert [p.log_time_ns for p in poses] == [e.stamp_ns for e in gt.entries] == [t.log_time_ns for t in tfs]
    for pose, tf, e in zip(poses, tfs, gt.entries):
        values = np.array([float(v) for v in e.values])
        R = quat_to_matrix(values[3:])
        got = decode_pose(pose.message)
        assert np.abs(got[:3, 3] - values[:3]).max() < 1e-9
        assert np.abs(got[:3, :3] - R).max() < 1e-9
        assert pose.message.frame_id == T.GT_WORLD_FRAME
        [(parent, child, Ttf)] = decode_frame_transforms(tf.message)
        assert (parent, child) == (T.GT_WORLD_FRAME, T.GT_CAMERA_FRAME)
        np.testing.assert_allclose(Ttf, got, atol=1e-12)


def test_calibration_is_fr1(converted):
    out, _ = converted
    f = McapFile(out)
    [cal] = list(f.messages([T.COLOR_CALIBRATION]))
    intr = decode_calibration(cal.message)
    assert (intr.fx, intr.fy, intr.cx, intr.cy) == (517.3, 516.5, 318.6, 255.3)
    assert intr.distortion == (0.2624, -0.9531, -0.0054, 0.0026, 1.1633) and intr.distortion_model == "plumb_bob"
    assert (intr.width, intr.height) == (640, 480) and cal.message.frame_id == T.CAMERA_FRAME
    [dcal] = list(f.messages([T.DEPTH_CALIBRATION]))
    assert decode_calibration(dcal.message) == intr  # registered 1:1: the colour camera, distortion included


def test_frame_source_reads_converted_frames(converted, fixtures_dir):
    out, _ = converted
    frames = list(FrameSource(out))
    assert len(frames) == 3
    first = frames[0]
    assert first.timestamp_ns == parse_stamp_ns("1305031102.211214")
    assert first.depth is not None and first.depth_timestamp_ns == parse_stamp_ns("1305031102.226738")
    assert frames[1].depth is None and frames[2].depth is None
    assert all(f.gt_T_world_camera is not None for f in frames)
    bgr = cv2.imread(str(fixtures_dir / "tum_fr1_xyz_frames/rgb/1305031102.211214.png"))
    np.testing.assert_array_equal(first.rgb, bgr[:, :, ::-1])
    assert first.intrinsics == COLOR_CAMERAS["fr1"]


def test_options_drop_unpaired_camera_and_determinism(fr1_frames, tmp_path, capsys, assert_valid_mcap):
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    assert main(["convert", "tum", str(fr1_frames), "-o", str(a), "--drop-unpaired", "--camera", "fr3"]) == 0
    text = capsys.readouterr().out
    assert "frames 1, colour-depth pairs 1, dropped colour without depth: 2" in text
    assert_valid_mcap(a)
    f = McapFile(a)
    assert {t: s.count for t, s in f.scan().topics.items()}[T.COLOR_IMAGE] == 1
    assert decode_calibration(next(f.messages([T.COLOR_CALIBRATION])).message).fx == 535.4
    assert f.metadata()["recording"][M.UNPAIRED_COLOR] == "dropped"
    # the same input gives the same bytes, with or without verification and whatever the worker count
    assert main(["convert", "tum", str(fr1_frames), "-o", str(b), "--drop-unpaired", "--camera", "fr3",
                 "--no-verify", "--workers", "1"]) == 0
    assert a.read_bytes() == b.read_bytes()
    # a tighter tolerance loses the only pair (dt = 15.5 ms)
    assert main(["convert", "tum", str(fr1_frames), "-o", str(c), "--max-dt", "0.01", "--compression", "zstd"]) == 0
    assert "colour-depth pairs 0" in capsys.readouterr().out
    assert_valid_mcap(c)
    assert T.DEPTH_IMAGE not in McapFile(c).topics()


def test_accelerometer_becomes_the_imu_channel(fr1_frames, tmp_path, assert_valid_mcap):
    rows = [(f"1305031102.{k:06d}", 0.1 * i, -9.8, 0.01 * i) for i, k in enumerate(range(100000, 500000, 20000))]
    (fr1_frames / "accelerometer.txt").write_text(
        "# accelerometer data\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp ax ay az\n"
        + "".join(f"{t} {ax:.4f} {ay:.4f} {az:.4f}\n" for t, ax, ay, az in rows))
    out = tmp_path / "imu.mcap"
    convert_tum(fr1_frames, out)
    assert_valid_mcap(out)
    f = McapFile(out)
    imu = [decode_imu(m.message) for m in f.messages([T.IMU])]
    assert [s.timestamp_ns for s in imu] == [parse_stamp_ns(r[0]) for r in rows]
    np.testing.assert_allclose([s.linear_acceleration for s in imu], [r[1:] for r in rows], atol=1e-9)
    assert f.metadata()["recording"][M.HAS_IMU] == "true"
    times = [m.log_time_ns for m in f.messages()]
    assert f.scan().file_order_backwards == 0 and times == sorted(times)


def test_rolling_shutter_readout_is_recorded(fr1_frames, tmp_path, capsys):
    from converters.tum.cameras import TUM_READOUT_S

    def readout(*args: str) -> str:
        out = tmp_path / f"r{len(list(tmp_path.iterdir()))}.mcap"
        assert main(["convert", "tum", str(fr1_frames), "-o", str(out), *args]) == 0
        value = McapFile(out).metadata()["recording"][M.COLOR_READOUT_S]
        assert FrameSource(out).color_readout_s == float(value)
        assert all(f.color_readout_s == float(value) for f in FrameSource(out))
        return value

    assert float(readout()) == TUM_READOUT_S  # a TUM camera set (fr1 from the name)
    assert float(readout("--readout-ms", "0")) == 0.0  # a global shutter, said
    assert float(readout("--readout-ms", "31.5")) == 0.0315
    assert float(readout("--intrinsics", "525,525,319.5,239.5")) == 0.0  # a user's camera: not known
    assert float(readout("--camera", "ros")) == 0.0  # the ROS-default guess: not known either
    assert float(readout("--camera", "fr2")) == TUM_READOUT_S
    capsys.readouterr()
    assert main(["convert", "tum", str(fr1_frames), "-o", str(tmp_path / "bad.mcap"), "--readout-ms", "900"]) != 0
    assert "--readout-ms must be between 0 and 200" in capsys.readouterr().err
    assert not (tmp_path / "bad.mcap").exists()
