"""A TUM-style folder from another camera: its depth scale, its intrinsics (said loudly), interval stamps."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.messages import decode_calibration, decode_depth
from data_schemas.reader import McapFile
from scenevggt.cli import main


@pytest.fixture
def own(tmp_path, fixtures_dir) -> Path:
    """The fr1 frames in a folder whose name says nothing about the camera."""
    dst = tmp_path / "my_capture"
    shutil.copytree(fixtures_dir / "tum_fr1_xyz_frames", dst)
    for name in ("rgb.txt", "depth.txt"):  # drop the header naming the TUM bag
        text = (dst / name).read_text().splitlines()
        (dst / name).write_text("\n".join(line for line in text if "freiburg" not in line) + "\n")
    return dst


def _calibration(out: Path):
    return decode_calibration(next(McapFile(out).messages([T.COLOR_CALIBRATION])).message)


def _depth(out: Path) -> np.ndarray:
    return decode_depth(next(McapFile(out).messages([T.DEPTH_IMAGE])).message)


def test_millimetre_depth_warns_at_the_tum_scale_and_reads_right_with_depth_scale(own, tmp_path, capsys):
    png = next((own / "depth").glob("*.png"))
    raw = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    tum_metres = np.where(raw > 0, raw / 5000.0, np.nan)
    mm = np.round(raw / 5.0).astype(np.uint16)  # the same scene as a millimetre (RealSense-style) PNG
    cv2.imwrite(str(png), mm)

    assert main(["convert", "tum", str(own), "-o", str(tmp_path / "a.mcap")]) == 0
    err = capsys.readouterr().err
    assert "WARNING: depth looks implausible: median 0.2" in err and "--depth-scale 1000 it would be" in err

    assert main(["convert", "tum", str(own), "-o", str(tmp_path / "b.mcap"), "--depth-scale", "1000"]) == 0
    assert "WARNING" not in capsys.readouterr().err
    depth = _depth(tmp_path / "b.mcap")
    assert 0.9 < np.nanmedian(depth) < 1.5
    np.testing.assert_allclose(depth, tum_metres, atol=0.0006, equal_nan=True)  # mm rounding


def test_unnamed_folder_says_the_ros_default_is_a_guess(own, tmp_path, capsys):
    assert main(["convert", "tum", str(own), "-o", str(tmp_path / "o.mcap")]) == 0
    out = capsys.readouterr().out
    assert "intrinsics: fx=525 fy=525 cx=319.5 cy=239.5" in out and "ROS default (a guess" in out
    assert "--intrinsics fx,fy,cx,cy or --calibration FILE" in out


def test_named_folder_says_why_it_chose_fr1(fixtures_dir, tmp_path, capsys):
    assert main(["convert", "tum", str(fixtures_dir / "tum_fr1_xyz_frames"), "-o", str(tmp_path / "o.mcap")]) == 0
    out = capsys.readouterr().out
    assert "intrinsics: fx=517.3 fy=516.5 cx=318.6 cy=255.3 for 640x480 — TUM fr1 calibration, because the name" in out


@pytest.mark.parametrize("spec, expected", [("600,601,320.5,241", (600, 601, 320.5, 241)),
                                            # halved about pixel centres: (641.5 + 0.5) / 2 - 0.5
                                            ("1200,1202,641.5,482.5,1280,960", (600, 601, 320.5, 241))])
def test_intrinsics_option(own, tmp_path, capsys, spec, expected):
    out = tmp_path / "o.mcap"
    assert main(["convert", "tum", str(own), "-o", str(out), "--intrinsics", spec]) == 0
    assert "from --intrinsics" in capsys.readouterr().out
    c = _calibration(out)
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (*expected, 640, 480)
    assert McapFile(out).metadata()["recording"][M.CAMERA_MODEL] == "user_intrinsics"


def test_calibration_file_as_record_reads_it(own, tmp_path, capsys):
    yaml = tmp_path / "cam.yaml"
    yaml.write_text("image_width: 640\nimage_height: 480\ncamera_name: d435\n"
                    "camera_matrix: {rows: 3, cols: 3, data: [610.5, 0, 322.25, 0, 611.0, 236.5, 0, 0, 1]}\n"
                    "distortion_model: plumb_bob\n"
                    "distortion_coefficients: {rows: 1, cols: 5, data: [0.1, -0.2, 0.001, 0.002, 0.05]}\n")
    out = tmp_path / "o.mcap"
    assert main(["convert", "tum", str(own), "-o", str(out), "--calibration", str(yaml)]) == 0
    assert f"from the calibration file {yaml}" in capsys.readouterr().out
    c = _calibration(out)
    assert (c.fx, c.fy, c.cx, c.cy) == (610.5, 611.0, 322.25, 236.5)
    assert c.distortion == pytest.approx((0.1, -0.2, 0.001, 0.002, 0.05))


@pytest.mark.parametrize("extra, message", [
    (["--intrinsics", "600,601,320"], "--intrinsics '600,601,320': expected fx,fy,cx,cy or fx,fy,cx,cy,width,height"),
    (["--intrinsics=-1,600,320,240"], "focal lengths must be positive"),
    (["--intrinsics", "600,600,320,240", "--camera", "fr2"], "--intrinsics and --camera both choose the intrinsics"),
    (["--calibration", "nope.yaml"], "nope.yaml: no such calibration file"),
    (["--depth-scale", "0"], "--depth-scale must be a positive number"),
    (["--fps", "-3"], "--fps must be positive"),
])
def test_bad_camera_options(own, tmp_path, capsys, extra, message):
    out = tmp_path / "o.mcap"
    assert main(["convert", "tum", str(own), "-o", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("scenevggt convert tum: error: ") and message in err[0], err
    assert not out.exists()


def test_interval_column_is_named_and_fps_rebuilds_times(own, tmp_path, capsys):
    for name in ("rgb.txt", "depth.txt"):
        rows = [line.split() for line in (own / name).read_text().splitlines() if line and not line.startswith("#")]
        (own / name).write_text("".join(f"0.0333{i % 2} {path}\n" for i, (_, path) in enumerate(rows)))
    out = tmp_path / "o.mcap"
    assert main(["convert", "tum", str(own), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{own / 'rgb.txt'}:2: timestamp 0.03331 is earlier" not in err  # 0.03330 -> 0.03331 increases
    assert "the first column looks like per-frame intervals (all 3 values between 0.0333 and 0.03331 s)" in err
    assert "pass --fps N" in err and not out.exists()

    (own / "groundtruth.txt").unlink()  # its times belong to the original stamps
    assert main(["convert", "tum", str(own), "-o", str(out), "--fps", "30"]) == 0
    assert "times rebuilt from the row order at 30 fps" in capsys.readouterr().out
    stamps = [m.log_time_ns for m in McapFile(out).messages([T.COLOR_IMAGE])]
    assert stamps == [0, 33333333, 66666667]
    assert [m.log_time_ns for m in McapFile(out).messages([T.DEPTH_IMAGE])] == [0]
