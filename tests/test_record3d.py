"""Record3D .r3d -> MCAP: synthetic archives (with and without per-frame timestamps), checked exactly."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import cv2
import lzfse
import numpy as np
import pytest

from converters.phone_common import ARKIT_TO_OPENCV
from converters.record3d.convert import convert_record3d
from data_schemas import FrameSource, McapFile
from data_schemas import topics as T
from data_schemas.messages import decode_calibration, decode_confidence, decode_pose, stamp_ns
from data_schemas.records import CameraIntrinsics
from data_schemas.transforms import matrix_to_quat, quat_to_matrix
from scenevggt.cli import main as cli_main
from scenevggt.errors import InputError

W, H = 48, 64  # portrait RGB, as Record3D stores it
DW, DH = 12, 16  # LiDAR depth, same orientation
K = np.array([[40.0, 0.0, 23.875], [0.0, 40.5, 31.625], [0.0, 0.0, 1.0]])
FPS = 60


def make_r3d(path: Path, n: int = 12, *, timestamps: bool = True, drop: tuple[str, ...] = (), seed: int = 1,
             metadata_overrides: dict | None = None, members: dict[str, bytes] | None = None) -> dict:
    rng = np.random.default_rng(seed)
    poses_cv, poses_row, jpegs, depth, conf = [], [], [], {}, {}
    for i in range(n):
        T_cv = np.eye(4)
        T_cv[:3, :3] = quat_to_matrix(rng.normal(size=4))  # a random rotation
        T_cv[:3, 3] = rng.uniform(-1, 1, size=3)
        poses_cv.append(T_cv)
        T_arkit = T_cv @ ARKIT_TO_OPENCV
        poses_row.append([float(v) for v in matrix_to_quat(T_arkit[:3, :3])] + [float(v) for v in T_arkit[:3, 3]])
        img = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
        jpegs.append(cv2.imencode(".jpg", img)[1].tobytes())
        d = rng.uniform(0.2, 4.0, size=(DH, DW)).astype(np.float32)
        d[3, 4] = 0.0
        d[5, 6] = np.nan
        depth[i] = d
        conf[i] = rng.integers(0, 3, size=(DH, DW), dtype=np.uint8)
    meta = {"K": [float(v) for v in K.T.flatten()], "w": W, "h": H, "dw": DW, "dh": DH, "fps": FPS,
            "poses": poses_row, "cameraType": 1, "initPose": [0, 0, 0, 1, 0, 0, 0]}
    stamps = [int(round(i * 1e9 / FPS)) for i in range(n)]
    if timestamps:
        text = [f"{5000.5 + i * 0.016:.6f}" for i in range(n)]
        meta["frameTimestamps"] = [float(t) for t in text]
        stamps = [int(t.replace(".", "")) * 1000 for t in text]
    meta.update(metadata_overrides or {})
    for key in drop:
        meta.pop(key, None)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("metadata", json.dumps(meta))
        content = {}
        for i in range(n):
            content[f"rgbd/{i}.jpg"] = jpegs[i]
            content[f"rgbd/{i}.depth"] = lzfse.compress(depth[i].astype("<f4").tobytes())
            content[f"rgbd/{i}.conf"] = lzfse.compress(conf[i].tobytes())
        content["sound.aac"] = b"\x00" * 16
        content.update(members or {})  # replacements for the bad-input tests
        for name, data in content.items():
            z.writestr(name, data)
    return dict(poses=poses_cv, jpegs=jpegs, depth=depth, conf=conf, stamps=stamps)


def _by_topic(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for m in McapFile(path).messages():
        out.setdefault(m.topic, []).append(m)
    return out


@pytest.mark.parametrize("timestamps", [True, False], ids=["frameTimestamps", "fps-only"])
def test_r3d_converts_exactly(tmp_path, timestamps, assert_valid_mcap):
    src = tmp_path / "scan.r3d"
    expected = make_r3d(src, timestamps=timestamps)
    out = tmp_path / "scan.mcap"
    report = convert_record3d(src, out)
    assert_valid_mcap(out)
    msgs = _by_topic(out)
    assert report.frames == 12 and report.pairs == 12 and report.dropped == {}

    color = msgs[T.COLOR_IMAGE]
    assert [m.log_time_ns for m in color] == expected["stamps"]  # numeric frame order: 0, 1, ..., 9, 10, 11
    assert [stamp_ns(m.message) for m in color] == expected["stamps"]
    assert [m.message.data for m in color] == expected["jpegs"]  # passed through byte for byte
    assert all(m.message.format == "jpeg" for m in color)

    for m, i in zip(msgs[T.DEPTH_IMAGE], range(12)):
        assert (m.message.encoding, m.message.width, m.message.height) == ("32FC1", DW, DH)
        stored = np.frombuffer(m.message.data, dtype="<f4").reshape(DH, DW)
        np.testing.assert_array_equal(stored, expected["depth"][i])  # NaN and 0 kept as recorded
        assert m.log_time_ns == expected["stamps"][i]
    for m, i in zip(msgs[T.DEPTH_CONFIDENCE], range(12)):
        np.testing.assert_array_equal(decode_confidence(m.message), expected["conf"][i])

    for m, T_expected in zip(msgs[T.GT_POSE], expected["poses"]):
        np.testing.assert_allclose(decode_pose(m.message), T_expected, atol=1e-9)

    color_intr = decode_calibration(msgs[T.COLOR_CALIBRATION][0].message)
    assert color_intr == CameraIntrinsics(W, H, 40.0, 40.5, 23.875, 31.625)  # column-major K read right
    depth_intr = decode_calibration(msgs[T.DEPTH_CALIBRATION][0].message)
    assert depth_intr == color_intr.scaled(DW, DH)
    assert depth_intr.fx == pytest.approx(10.0) and depth_intr.cy == pytest.approx((31.625 + 0.5) / 4 - 0.5)

    meta = McapFile(out).metadata()[T.RECORDING_METADATA]
    assert meta["source_format"] == "record3d" and meta["depth_units"] == "metres"
    assert meta["time_source"] == ("recorded" if timestamps else "synthesised")
    assert ("device uptime" in meta["notes"]) == timestamps
    assert "passed through" in meta["notes"] and "cameraType=1" in meta["notes"]


def test_frame_source_reads_r3d_conversion(tmp_path):
    src = tmp_path / "scan.r3d"
    expected = make_r3d(src, n=3)
    out = tmp_path / "scan.mcap"
    convert_record3d(src, out)
    frames = list(FrameSource(out))
    assert len(frames) == 3
    f = frames[2]
    assert f.rgb.shape == (H, W, 3) and f.depth.shape == (DH, DW)
    d = expected["depth"][2].copy()
    d[~(d > 0)] = np.nan
    np.testing.assert_array_equal(f.depth, d)
    np.testing.assert_allclose(f.gt_T_world_camera, expected["poses"][2], atol=1e-9)


def _assert_input_error(src: Path, out: Path, *fragments: str) -> None:
    with pytest.raises(InputError) as info:
        convert_record3d(src, out)
    for fragment in fragments:
        assert fragment in str(info.value)
    assert not out.exists()
    assert not list(out.parent.glob(f"*{out.name}*"))


def test_not_a_zip_and_not_an_r3d(tmp_path):
    bad = tmp_path / "bad.r3d"
    bad.write_bytes(b"this is not a zip file")
    _assert_input_error(bad, tmp_path / "o.mcap", "bad.r3d", "not a zip")
    other = tmp_path / "other.r3d"
    with zipfile.ZipFile(other, "w") as z:
        z.writestr("readme.txt", "hello")
    _assert_input_error(other, tmp_path / "o.mcap", "other.r3d", "'metadata'", "not a Record3D")


def test_missing_metadata_keys(tmp_path):
    src = tmp_path / "scan.r3d"
    make_r3d(src, n=2, drop=("K", "dh"))
    _assert_input_error(src, tmp_path / "o.mcap", "scan.r3d", "missing key(s) K, dh")


def test_no_time_information(tmp_path):
    src = tmp_path / "scan.r3d"
    make_r3d(src, n=2, timestamps=False, drop=("fps",))
    _assert_input_error(src, tmp_path / "o.mcap", "neither frameTimestamps", "fps")


def test_bad_depth_members(tmp_path):
    src = tmp_path / "scan.r3d"
    make_r3d(src, n=2, members={"rgbd/1.depth": lzfse.compress(b"\x00" * 100)})
    _assert_input_error(src, tmp_path / "o.mcap", "rgbd/1.depth", "25 values", "12 x 16")
    src2 = tmp_path / "scan2.r3d"
    make_r3d(src2, n=2, members={"rgbd/0.depth": b"not lzfse at all"})
    _assert_input_error(src2, tmp_path / "o.mcap", "rgbd/0.depth", "LZFSE")


def test_corrupt_jpeg(tmp_path):
    src = tmp_path / "scan.r3d"
    make_r3d(src, n=3, members={"rgbd/2.jpg": b"\xff\xd8\xff\xe0" + b"\x00" * 40})
    _assert_input_error(src, tmp_path / "o.mcap", "rgbd/2.jpg")


def test_wrong_pose_shape(tmp_path):
    src = tmp_path / "scan.r3d"
    make_r3d(src, n=2, metadata_overrides={"poses": [[0, 0, 0, 1, 0, 0]] * 2})
    _assert_input_error(src, tmp_path / "o.mcap", "poses", "N x 7")


def test_cli(tmp_path, capsys):
    src = tmp_path / "scan.r3d"
    make_r3d(src, n=3)
    out = tmp_path / "scan.mcap"
    assert cli_main(["convert", "record3d", str(src), "-o", str(out)]) == 0
    assert "frames 3" in capsys.readouterr().out
    assert cli_main(["convert", "record3d", str(src), "-o", str(out)]) == 2  # exists, no --force
    assert cli_main(["convert", "record3d", str(src), "-o", str(out), "--force", "--no-verify"]) == 0
