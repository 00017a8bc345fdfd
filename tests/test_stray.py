"""Stray Scanner -> MCAP: synthetic captures in every layout the app has written, checked value by value."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from converters.phone_common import ARKIT_TO_OPENCV, STANDARD_GRAVITY
from converters.stray.convert import convert_stray
from data_schemas import FrameSource, McapFile
from data_schemas import topics as T
from data_schemas.json_messages import decode_imu
from data_schemas.messages import decode_calibration, decode_confidence, decode_frame_transforms, decode_pose, stamp_ns
from data_schemas.records import CameraIntrinsics
from data_schemas.transforms import matrix_to_quat, quat_to_matrix
from scenevggt.cli import main as cli_main
from scenevggt.errors import InputError, OutputError

W, H = 64, 48  # colour (video) size
DW, DH = 32, 24  # LiDAR depth size
K = np.array([[50.125, 0.0, 31.75], [0.0, 50.25, 23.5], [0.0, 0.0, 1.0]])
FPS = 10

# layouts: odometry header, timestamps, depth format, IMU unit (None: no imu.csv)
VERSIONS = {
    "2025": dict(header="full", depth="png", imu="g"),
    "2022": dict(header="full", depth="png", imu="m/s2"),
    "2021-08": dict(header="full", depth="npy", imu="g"),
    "2021-03": dict(header="short", depth="npy", imu=None),
    "2021-02-27": dict(header="none", depth="npy", imu=None),
    "2021-02-pre": dict(header="none", depth=None, imu=None),  # raw ARKit quaternions
}


def _image(i: int) -> np.ndarray:
    """Smooth BGR frames that survive mp4v + JPEG with small error; each frame different."""
    yy, xx = np.mgrid[0:H, 0:W]
    img = np.stack([(xx * 3 + i * 20) % 256, (yy * 4 + i * 30) % 256, np.full_like(xx, 60 + i * 25)], axis=-1)
    return cv2.GaussianBlur(img.astype(np.uint8), (7, 7), 0)


def write_video(path: Path, frames: list[np.ndarray], fps: int = FPS) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (W, H))
    assert writer.isOpened(), "OpenCV cannot write mp4v here"
    for f in frames:
        writer.write(f)
    writer.release()


def make_capture(root: Path, version: str, n: int = 5, *, missing_depth: tuple[int, ...] = (),
                 extra_columns: bool = False, seed: int = 0) -> dict:
    """A capture folder in the given layout, plus the values the converter must produce."""
    spec = VERSIONS[version]
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True)
    frames = [_image(i) for i in range(n)]
    write_video(root / "rgb.mp4", frames)
    (root / "camera_matrix.csv").write_text("\n".join(", ".join(repr(float(v)) for v in row) for row in K) + "\n")
    stamps_text = [f"{1000.25 + i * 0.016667:.6f}" for i in range(n)]
    poses_cv, depth, conf, lines = [], {}, {}, []
    for i in range(n):
        T_cv = np.eye(4)
        T_cv[:3, :3] = quat_to_matrix(rng.normal(size=4))  # a random rotation
        T_cv[:3, 3] = rng.uniform(-2, 2, size=3)
        poses_cv.append(T_cv)
        written = T_cv @ ARKIT_TO_OPENCV if version == "2021-02-pre" else T_cv  # raw ARKit axes back then
        q = matrix_to_quat(written[:3, :3])
        if rng.random() < 0.5:
            q = -q  # the sign of a quaternion is arbitrary
        cells = [repr(float(v)) for v in written[:3, 3]] + [repr(float(v)) for v in q]
        if spec["header"] == "full":
            cells = [stamps_text[i], f"{i:06d}"] + cells
            if extra_columns:
                cells += [repr(50.125 + i), repr(50.25 + i), repr(31.75), repr(23.5)]
        lines.append(", ".join(cells))
    header = {"full": "timestamp, frame, x, y, z, qx, qy, qz, qw", "short": "x, y, z, qx, qy, qz, qw",
              "none": None}[spec["header"]]
    if header and extra_columns:
        header += ", fx, fy, cx, cy"
    (root / "odometry.csv").write_text("\n".join(([header] if header else []) + lines) + "\n")
    if spec["depth"]:
        (root / "depth").mkdir()
        (root / "confidence").mkdir()
        for i in range(n):
            if i in missing_depth:
                continue
            d = rng.integers(200, 5000, size=(DH, DW), dtype=np.uint16)
            d[0, :5] = 0  # no data
            c = rng.integers(0, 3, size=(DH, DW), dtype=np.uint8)
            depth[i], conf[i] = d, c
            if spec["depth"] == "png":
                assert cv2.imwrite(str(root / "depth" / f"{i:06d}.png"), d)
            else:
                np.save(root / "depth" / f"{i:06d}.npy", d)
            assert cv2.imwrite(str(root / "confidence" / f"{i:06d}.png"), c)
    imu = []
    if spec["imu"]:
        scale = 1.0 if spec["imu"] == "g" else 9.81
        rows = ["timestamp, a_x, a_y, a_z, alpha_x, alpha_y, alpha_z"]
        for k in range(12):
            a = np.array([0.01 * k, -0.98, 0.05]) * scale
            g = np.array([0.1, -0.2, 0.3 + 0.01 * k])
            t = f"{1000.24 + k * 0.01:.6f}"
            rows.append(", ".join([t] + [repr(float(v)) for v in a] + [repr(float(v)) for v in g]))
            imu.append((t, a * (STANDARD_GRAVITY if spec["imu"] == "g" else 1.0), g))
        (root / "imu.csv").write_text("\n".join(rows) + "\n")
    if spec["header"] == "full":
        stamps = [int(s.replace(".", "")) * 1000 for s in stamps_text]
    else:
        stamps = [int(round(i * 1e9 / FPS)) for i in range(n)]
    return dict(frames=frames, poses=poses_cv, depth=depth, conf=conf, stamps=stamps, imu=imu)


def _by_topic(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for m in McapFile(path).messages():
        out.setdefault(m.topic, []).append(m)
    return out


@pytest.mark.parametrize("version", list(VERSIONS))
def test_every_layout_converts_exactly(tmp_path, version, assert_valid_mcap):
    src = tmp_path / "a1b2c3d4e5"
    expected = make_capture(src, version)
    out = tmp_path / "out.mcap"
    report = convert_stray(src, out)
    assert_valid_mcap(out)
    msgs = _by_topic(out)
    n = len(expected["poses"])
    assert report.frames == n

    color = msgs[T.COLOR_IMAGE]
    assert [m.log_time_ns for m in color] == expected["stamps"]
    assert [stamp_ns(m.message) for m in color] == expected["stamps"]
    for m, src_bgr in zip(color, expected["frames"]):
        assert m.message.format == "jpeg"
        bgr = cv2.imdecode(np.frombuffer(m.message.data, np.uint8), cv2.IMREAD_COLOR)
        assert bgr.shape == (H, W, 3)
        assert np.abs(bgr.astype(int) - src_bgr.astype(int)).mean() < 8  # video + JPEG: lossy, close

    poses = msgs[T.GT_POSE]
    assert [m.log_time_ns for m in poses] == expected["stamps"]
    for m, T_expected in zip(poses, expected["poses"]):
        assert m.message.frame_id == T.GT_WORLD_FRAME
        np.testing.assert_allclose(decode_pose(m.message), T_expected, atol=1e-9)
    parent, child, T_tf = decode_frame_transforms(msgs[T.GT_TF][0].message)[0]
    assert (parent, child) == (T.GT_WORLD_FRAME, T.GT_CAMERA_FRAME)
    np.testing.assert_allclose(T_tf, expected["poses"][0], atol=1e-9)

    calib = decode_calibration(msgs[T.COLOR_CALIBRATION][0].message)
    assert calib == CameraIntrinsics(W, H, K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    assert msgs[T.COLOR_CALIBRATION][0].message.frame_id == T.CAMERA_FRAME

    meta = McapFile(out).metadata()[T.RECORDING_METADATA]
    assert meta["source_format"] == "stray"
    assert "JPEG quality 95" in meta["notes"]
    if VERSIONS[version]["header"] == "full":
        assert meta["time_source"] == "recorded" and "device uptime" in meta["notes"]
    else:
        assert meta["time_source"] == "synthesised" and meta["time_synthesis"].startswith("frame_index / 10 Hz")

    if VERSIONS[version]["depth"]:
        depth = msgs[T.DEPTH_IMAGE]
        assert [m.log_time_ns for m in depth] == expected["stamps"]
        for m, i in zip(depth, sorted(expected["depth"])):
            assert (m.message.encoding, m.message.width, m.message.height) == ("16UC1", DW, DH)
            assert m.message.frame_id == T.DEPTH_CAMERA_FRAME
            stored = np.frombuffer(m.message.data, dtype="<u2").reshape(DH, DW)
            np.testing.assert_array_equal(stored, expected["depth"][i])
        for m, i in zip(msgs[T.DEPTH_CONFIDENCE], sorted(expected["conf"])):
            assert m.message.encoding == "mono8"
            np.testing.assert_array_equal(decode_confidence(m.message), expected["conf"][i])
        dcal = decode_calibration(msgs[T.DEPTH_CALIBRATION][0].message)
        assert dcal == CameraIntrinsics(W, H, *K[[0, 1, 0, 1], [0, 1, 2, 2]]).scaled(DW, DH)
        assert (dcal.width, dcal.height) == (DW, DH)
        assert dcal.fx == pytest.approx(K[0, 0] / 2) and dcal.cx == pytest.approx((K[0, 2] + 0.5) / 2 - 0.5)
        assert msgs[T.DEPTH_CALIBRATION][0].message.frame_id == T.DEPTH_CAMERA_FRAME
        assert len(msgs[T.COLOR_CALIBRATION]) == 1 and len(msgs[T.DEPTH_CALIBRATION]) == 1  # written on change only
        assert meta["depth_units"] == "millimetres" and "share the optical centre" in meta["notes"]
        assert "low-confidence depth is kept" in meta["notes"]
    else:
        assert T.DEPTH_IMAGE not in msgs

    if VERSIONS[version]["imu"]:
        imu = msgs[T.IMU]
        assert len(imu) == len(expected["imu"])
        for m, (t_text, a, g) in zip(sorted(imu, key=lambda m: m.log_time_ns), expected["imu"]):
            sample = decode_imu(m.message)
            assert sample.timestamp_ns == m.log_time_ns == int(t_text.replace(".", "")) * 1000
            np.testing.assert_allclose(sample.linear_acceleration, a, rtol=1e-9)
            np.testing.assert_allclose(sample.angular_velocity, g, rtol=1e-9)
        assert f"source accelerometer unit {VERSIONS[version]['imu']}" in meta["notes"]
    else:
        assert T.IMU not in msgs


def test_frame_source_reads_the_conversion(tmp_path):
    src = tmp_path / "cap"
    expected = make_capture(src, "2022", n=4)
    out = tmp_path / "out.mcap"
    convert_stray(src, out)
    frames = list(FrameSource(out))
    assert len(frames) == 4
    f = frames[1]
    assert f.rgb.shape == (H, W, 3) and f.depth.shape == (DH, DW)
    expected_m = expected["depth"][1].astype(np.float32) / 1000.0
    expected_m[expected_m == 0] = np.nan
    np.testing.assert_array_equal(f.depth, expected_m)
    np.testing.assert_array_equal(f.depth_confidence, expected["conf"][1])
    assert (f.depth_intrinsics.width, f.depth_intrinsics.height) == (DW, DH)
    np.testing.assert_allclose(f.gt_T_world_camera, expected["poses"][1], atol=1e-9)


def test_missing_depth_frame_is_reported_not_invented(tmp_path):
    src = tmp_path / "cap"
    expected = make_capture(src, "2022", n=5, missing_depth=(2,))
    out = tmp_path / "out.mcap"
    report = convert_stray(src, out)
    msgs = _by_topic(out)
    times = [m.log_time_ns for m in msgs[T.DEPTH_IMAGE]]
    assert times == [t for i, t in enumerate(expected["stamps"]) if i != 2]
    assert len(msgs[T.DEPTH_CONFIDENCE]) == 4
    assert report.frames == 5 and report.pairs == 4
    assert report.dropped == {"frames without depth (no sceneDepth)": 1}


def test_extra_odometry_columns_give_per_frame_intrinsics(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=3, extra_columns=True)
    out = tmp_path / "out.mcap"
    convert_stray(src, out)
    calibs = [decode_calibration(m.message) for m in _by_topic(out)[T.COLOR_CALIBRATION]]
    assert [c.fx for c in calibs] == [50.125, 51.125, 52.125]


def test_quaternion_override(tmp_path):
    src = tmp_path / "cap"
    expected = make_capture(src, "2021-02-pre", n=3)
    out = tmp_path / "out.mcap"
    convert_stray(src, out, quaternion="opencv")  # wrong on purpose: the file's raw ARKit axes stay unflipped
    pose = decode_pose(_by_topic(out)[T.GT_POSE][0].message)
    np.testing.assert_allclose(pose, expected["poses"][0] @ ARKIT_TO_OPENCV, atol=1e-9)


def _assert_input_error(src: Path, out: Path, *fragments: str, **kwargs) -> None:
    with pytest.raises(InputError) as info:
        convert_stray(src, out, **kwargs)
    for fragment in fragments:
        assert fragment in str(info.value)
    assert not out.exists()
    assert not list(out.parent.glob(f"*{out.name}*"))  # no temp file left either


def test_corrupt_video(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=3)
    (src / "rgb.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(range(256)) * 8)
    _assert_input_error(src, tmp_path / "out.mcap", "rgb.mp4")


def test_truncated_video(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=8)
    write_video(src / "rgb.mp4", [_image(0), _image(1)])  # 2 frames for 8 poses
    _assert_input_error(src, tmp_path / "out.mcap", "rgb.mp4", "2 decodable frames", "8 rows")


def test_wrong_column_count(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=3)
    lines = (src / "odometry.csv").read_text().splitlines()
    lines[2] = lines[2] + ", 7.0"
    (src / "odometry.csv").write_text("\n".join(lines))
    _assert_input_error(src, tmp_path / "out.mcap", "odometry.csv", "line 3", "10 columns, expected 9")


def test_headerless_wrong_column_count(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2021-02-27", n=3)
    (src / "odometry.csv").write_text("0.1, 0.2, 0.3, 0.0, 0.0, 0.0\n")
    _assert_input_error(src, tmp_path / "out.mcap", "odometry.csv", "6 columns, expected 7")


def test_bad_imu_rows_and_ambiguous_unit(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=3)
    good = (src / "imu.csv").read_text()
    (src / "imu.csv").write_text(good + "1001.0, 1.0, 2.0\n")
    _assert_input_error(src, tmp_path / "out.mcap", "imu.csv", "3 columns, expected 7")
    (src / "imu.csv").write_text("timestamp, a_x, a_y, a_z, alpha_x, alpha_y, alpha_z\n1000.0, 3.0, 0, 0, 0, 0, 0\n")
    _assert_input_error(src, tmp_path / "out.mcap", "imu.csv", "--imu-unit")
    convert_stray(src, tmp_path / "ok.mcap", imu_unit="m/s2")
    (sample,) = [decode_imu(m.message) for m in _by_topic(tmp_path / "ok.mcap")[T.IMU]]
    assert sample.linear_acceleration == (3.0, 0.0, 0.0)


def test_missing_files_and_bad_matrix(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=3)
    (src / "camera_matrix.csv").write_text("1, 2\n3, 4\n")
    _assert_input_error(src, tmp_path / "out.mcap", "camera_matrix.csv", "expected 3")
    (src / "camera_matrix.csv").unlink()
    _assert_input_error(src, tmp_path / "out.mcap", "camera_matrix.csv", "missing")
    _assert_input_error(tmp_path / "nope", tmp_path / "out.mcap", "not a folder")


def test_bad_depth_file(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2021-08", n=3)
    np.save(src / "depth" / "000001.npy", np.zeros((DH, DW), dtype=np.float32))
    _assert_input_error(src, tmp_path / "out.mcap", "000001.npy", "float32")


def test_existing_output_needs_force(tmp_path):
    src = tmp_path / "cap"
    make_capture(src, "2022", n=2)
    out = tmp_path / "out.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(OutputError):
        convert_stray(src, out)
    assert out.read_bytes() == b"keep me"
    convert_stray(src, out, force=True)
    assert McapFile(out).topics() >= {T.COLOR_IMAGE, T.DEPTH_IMAGE}


def test_cli_and_determinism(tmp_path, capsys):
    src = tmp_path / "cap"
    make_capture(src, "2025", n=3)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    assert cli_main(["convert", "stray", str(src), "-o", str(a)]) == 0
    assert "frames 3" in capsys.readouterr().out
    assert cli_main(["convert", "stray", str(src), "-o", str(b), "--compression", "zstd"]) == 0
    c = tmp_path / "c.mcap"
    assert cli_main(["convert", "stray", str(src), "-o", str(c)]) == 0
    assert a.read_bytes() == c.read_bytes()  # same input, same bytes
    assert cli_main(["convert", "stray", str(tmp_path / "missing"), "-o", str(tmp_path / "x.mcap")]) == 2
    assert "not a folder" in capsys.readouterr().err
