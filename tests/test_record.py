"""Recorder: video-file and synthetic sources, encodings, metadata, drops, failures, signals, calibration."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from terminal_signals import hear_ctrl_c

from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.messages import decode_calibration, decode_depth
from data_schemas.reader import McapFile
from recorders.calibration import GUESSED_MODEL, load_calibration_file
from recorders.encoding import ColorCodec
from recorders.errors import CalibrationError, SourceError
from recorders.recorder import RecordOptions, record
from recorders.session import partial_path_for
from recorders.source import open_source
from recorders.synthetic_source import SyntheticSource
from scenevggt.cli import main as cli_main

REPO = Path(__file__).resolve().parents[1]
FPS = 25


def make_video(path: Path, frames: int, size=(160, 120), fps: int = FPS) -> list[np.ndarray]:
    """An MJPG AVI whose frames differ (number + colour); returns what OpenCV decodes back (RGB)."""
    w, h = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    for i in range(frames):
        img = np.zeros((h, w, 3), np.uint8)
        img[:] = ((i * 9) % 256, 255 - (i * 5) % 256, 60)
        cv2.putText(img, str(i), (10, h // 2), cv2.FONT_HERSHEY_SIMPLEX, 1.2, (255, 255, 255), 2)
        writer.write(img)
    writer.release()
    cap = cv2.VideoCapture(str(path))
    decoded = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        decoded.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    assert len(decoded) == frames
    return decoded


def color_stamps(path: Path) -> list[int]:
    return [m.log_time_ns for m in McapFile(path).messages([T.COLOR_IMAGE])]


def test_video_file_every_frame_increasing_stamps_valid(tmp_path, assert_valid_mcap):
    video = tmp_path / "clip.avi"
    decoded = make_video(video, 30)
    out = tmp_path / "s.mcap"
    start = 1_700_000_000.5
    rc = cli_main(["record", str(video), "-o", str(out), "--png", "--note", "hallway run 1",
                   "--start-time", str(start), "--quiet"])
    assert rc == 0 and out.is_file() and not partial_path_for(out).exists()
    assert_valid_mcap(out)
    stamps = color_stamps(out)
    assert len(stamps) == 30
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    expected = [int(round(start * 1e9)) + int(round(i * 1000.0 / FPS * 1e6)) for i in range(30)]
    assert stamps == expected
    frames = list(FrameSource(out))
    assert len(frames) == 30
    for f, ref in zip(frames, decoded):  # PNG is lossless: exactly what the video decodes to
        assert np.array_equal(f.rgb, ref)
    meta = McapFile(out).metadata()
    rec, info, stats = meta[T.RECORDING_METADATA], meta[T.RECORDER_METADATA], meta[T.RECORDER_STATS_METADATA]
    assert rec["camera_model"] == GUESSED_MODEL and info["calibration_guessed"] == "true"
    assert "hallway run 1" in rec["notes"] and info["operator_note"] == "hallway run 1"
    assert (info["width"], info["height"], info["device"]) == ("160", "120", "clip.avi")
    assert float(info["fps"]) == FPS and info["color_codec"] == "png"
    assert stats["frames"] == "30" and stats["dropped_frames"] == "0" and stats["end_reason"] == "end of stream"
    intr = frames[0].intrinsics
    assert (intr.width, intr.height, intr.fx, intr.fy) == (160, 120, 160.0, 160.0)


def test_recording_a_file_is_deterministic_and_jpeg_quality_applies(tmp_path):
    video = tmp_path / "clip.avi"
    decoded = make_video(video, 12)
    (tmp_path / "1").mkdir()
    (tmp_path / "2").mkdir()
    a, b, low = tmp_path / "1" / "s.mcap", tmp_path / "2" / "s.mcap", tmp_path / "low.mcap"
    for out, q in ((a, 95), (b, 95), (low, 20)):
        assert cli_main(["record", str(video), "-o", str(out), "--jpeg-quality", str(q), "--quiet"]) == 0
    assert a.read_bytes() == b.read_bytes()
    size = lambda p: sum(len(m.message.data) for m in McapFile(p).messages([T.COLOR_IMAGE]))
    assert size(low) < size(a)
    err_hi = np.mean([np.abs(f.rgb.astype(int) - r).mean() for f, r in zip(FrameSource(a), decoded)])
    err_lo = np.mean([np.abs(f.rgb.astype(int) - r).mean() for f, r in zip(FrameSource(low), decoded)])
    assert err_hi < 1.5 < err_lo  # measured 0.63 at quality 95, 2.9 at quality 20
    assert all(m.message.format == "jpeg" for m in McapFile(a).messages([T.COLOR_IMAGE]))


def test_synthetic_rgbd_depth_is_lossless_16uc1(tmp_path, assert_valid_mcap):
    out = tmp_path / "d.mcap"
    src = SyntheticSource(64, 48, frames=10, start_time_ns=5_000_000_000)
    report = record(src, RecordOptions(output=out, codec=ColorCodec("png"), status=False))
    assert (report.frames, report.depth_frames, report.dropped) == (10, 10, 0)
    assert_valid_mcap(out)
    depth_msgs = list(McapFile(out).messages([T.DEPTH_IMAGE]))
    assert [m.message.encoding for m in depth_msgs] == ["16UC1"] * 10
    ref = SyntheticSource(64, 48, frames=10)
    for m in depth_msgs:
        expected = ref.read().depth
        got = decode_depth(m.message)
        valid = expected > 0
        assert np.array_equal(np.round(got[valid] * 1000).astype(np.uint16), expected[valid])
        assert np.all(np.isnan(got[~valid]))
    frames = list(FrameSource(out))
    assert len(frames) == 10 and all(f.depth is not None and f.depth_intrinsics == f.intrinsics for f in frames)
    rec = McapFile(out).metadata()[T.RECORDING_METADATA]
    assert rec["depth_units"] == "millimetres" and rec["depth_encoding"] == "16UC1"


def test_float_depth_and_other_units_go_to_32fc1(tmp_path):
    rgb = np.zeros((8, 8, 3), np.uint8)
    counts = np.arange(64, dtype=np.uint16).reshape(8, 8) * 40
    out = tmp_path / "q.mcap"
    src = SyntheticSource(images=[(rgb, counts)], frames=2)
    src_read = src.read

    def quarter_mm():  # an L515-like unit of 0.25 mm per count
        f = src_read()
        if f is not None:
            f.depth_units_m = 0.00025
        return f

    src.read = quarter_mm
    record(src, RecordOptions(output=out, status=False))
    msg = next(McapFile(out).messages([T.DEPTH_IMAGE])).message
    assert msg.encoding == "32FC1"
    got = decode_depth(msg)
    np.testing.assert_allclose(got[counts > 0], counts[counts > 0] * 0.00025, rtol=1e-6)


class FailingSource(SyntheticSource):
    """Delivers some frames, then the 'device disappears'."""


def test_source_failing_mid_stream_ends_cleanly_with_message(tmp_path, assert_valid_mcap, capsys, monkeypatch):
    out = tmp_path / "f.mcap"
    report = record(SyntheticSource(32, 24, fail_after=7), RecordOptions(output=out, status=False))
    assert report.frames == 7 and report.end_reason == "source failed"
    assert "disappeared after 7 frames" in report.failure
    assert_valid_mcap(out)
    assert len(color_stamps(out)) == 7
    assert McapFile(out).metadata()[T.RECORDER_STATS_METADATA]["end_reason"] == "source failed"
    # the CLI path prints the reason and exits 0: the recording itself is fine
    import recorders.source as source_mod

    monkeypatch.setattr(source_mod, "open_source", lambda *a, **k: SyntheticSource(32, 24, fail_after=3))
    out2 = tmp_path / "f2.mcap"
    assert cli_main(["record", "synthetic", "-o", str(out2), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "source failed mid-stream" in err and "disappeared after 3 frames" in err
    assert "recorded 3 frames" in err
    assert McapFile(out2).has_summary and len(color_stamps(out2)) == 3


def test_source_failing_before_first_frame_writes_nothing(tmp_path):
    out = tmp_path / "none.mcap"
    with pytest.raises(SourceError, match="no frame was captured"):
        record(SyntheticSource(32, 24, fail_after=0), RecordOptions(output=out, status=False))
    assert not out.exists() and not partial_path_for(out).exists()


def test_missing_video_and_bad_spec_are_clear_errors(tmp_path, capsys):
    assert cli_main(["record", str(tmp_path / "nope.mp4"), "-o", str(tmp_path / "o.mcap")]) == 2
    assert "nope.mp4: no such video file" in capsys.readouterr().err
    with pytest.raises(SourceError, match="synthetic:WIDTHxHEIGHT"):
        open_source("synthetic:big")


def test_duration_limits_capture_time(tmp_path):
    out = tmp_path / "dur.mcap"
    report = record(SyntheticSource(32, 24, fps=None, frames=1000),
                    RecordOptions(output=out, duration_s=0.52, status=False))
    # stamps are k / 30 s: frames with t - t0 < 0.52 s are k = 0..15
    assert report.frames == 16 and report.end_reason.startswith("duration")
    stamps = color_stamps(out)
    assert stamps[-1] - stamps[0] < 520_000_000


def test_drops_are_counted_listed_and_reported(tmp_path, monkeypatch):
    """A live source faster than the writer: frames that find the queue full are dropped, never silently."""
    import recorders.recorder as rec_mod

    real = rec_mod.encode_frame

    def slow_encode(frame, codec):
        time.sleep(0.02)  # a writer that manages ~50 fps
        return real(frame, codec)

    monkeypatch.setattr(rec_mod, "encode_frame", slow_encode)
    out = tmp_path / "drops.mcap"
    src = SyntheticSource(32, 24, fps=400, frames=120)
    report = record(src, RecordOptions(output=out, queue_frames=4, status=False))
    assert report.dropped > 0 and report.frames + report.dropped == 120
    assert f"{report.dropped} frames were dropped" in report.text()
    stats = McapFile(out).metadata()[T.RECORDER_STATS_METADATA]
    dropped = json.loads(stats["dropped_timestamps_ns"])
    assert int(stats["dropped_frames"]) == report.dropped == len(dropped)
    written = set(color_stamps(out))
    all_stamps = {k * int(round(1e9 / 400)) for k in range(120)}
    assert written | set(dropped) == all_stamps and not written & set(dropped)


def test_existing_output_or_partial_refused(tmp_path, capsys):
    out = tmp_path / "s.mcap"
    out.write_bytes(b"keep")
    assert cli_main(["record", "synthetic:16x16", "-o", str(out), "--quiet", "--duration", "0.1"]) == 2
    assert "already exists" in capsys.readouterr().err and out.read_bytes() == b"keep"
    out2 = tmp_path / "t.mcap"
    partial_path_for(out2).write_bytes(b"crashed data")
    assert cli_main(["record", "synthetic:16x16", "-o", str(out2), "--quiet", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert "did not finish" in err and "scenevggt recover" in err
    assert partial_path_for(out2).read_bytes() == b"crashed data" and not out2.exists()


# --- calibration -----------------------------------------------------------------------------------------
OPENCV_YAML = """%YAML:1.0
---
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 300.5, 0., 159.5, 0., 301.25, 119.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.2, 0.001, 0.002, 0.05 ]
"""

ROS_YAML = """image_width: 160
image_height: 120
camera_name: webcam
camera_matrix:
  rows: 3
  cols: 3
  data: [150.0, 0.0, 80.0, 0.0, 151.0, 60.0, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.01, 0.02, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
"""


def test_opencv_and_ros_calibration_files(tmp_path):
    cv_file, ros_file = tmp_path / "cv.yaml", tmp_path / "ros.yaml"
    cv_file.write_text(OPENCV_YAML)
    ros_file.write_text(ROS_YAML)
    c = load_calibration_file(cv_file)
    assert c.fmt == "opencv" and (c.width, c.height) == (320, 240)
    fitted = c.fit(320, 240).intrinsics
    assert (fitted.fx, fitted.fy, fitted.cx, fitted.cy) == (300.5, 301.25, 159.5, 119.5)
    assert fitted.distortion == (0.1, -0.2, 0.001, 0.002, 0.05)
    half = c.fit(160, 120)  # same aspect ratio: rescaled, with a note
    assert half.intrinsics.fx == pytest.approx(150.25) and half.intrinsics.cx == pytest.approx(79.5)
    assert "rescaled" in half.note
    r = load_calibration_file(ros_file)
    assert r.fmt == "ros" and r.fit(160, 120).intrinsics.fy == 151.0 and r.distortion_model == "plumb_bob"
    # OpenCV's own writer produces a file we read back
    written = tmp_path / "written.yaml"
    fs = cv2.FileStorage(str(written), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", np.array([[500.0, 0, 320], [0, 505.0, 240], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.zeros((1, 5)))
    fs.release()
    w = load_calibration_file(written)
    assert w.width is None and w.fit(640, 480).intrinsics.fy == 505.0


def test_calibration_reaches_the_file(tmp_path):
    ros_file = tmp_path / "ros.yaml"
    ros_file.write_text(ROS_YAML)
    video = tmp_path / "clip.avi"
    make_video(video, 5)
    out = tmp_path / "c.mcap"
    assert cli_main(["record", str(video), "-o", str(out), "--calibration", str(ros_file), "--quiet"]) == 0
    cal = [decode_calibration(m.message) for m in McapFile(out).messages([T.COLOR_CALIBRATION])]
    assert len(cal) == 1 and (cal[0].fx, cal[0].fy, cal[0].cx, cal[0].cy) == (150.0, 151.0, 80.0, 60.0)
    assert cal[0].distortion == (0.01, 0.02, 0.0, 0.0, 0.0)
    meta = McapFile(out).metadata()
    assert meta[T.RECORDER_METADATA]["calibration_source"] == "file"
    assert meta[T.RECORDING_METADATA]["camera_model"] == "user"


@pytest.mark.parametrize("content, message", [
    ("image_width: 160\nimage_height: 120\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 2, 3]\n",
     "says 3x3 but has 3 values"),
    ("image_width: 160\nimage_height: 120\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
     "  data: [-5, 0, 80, 0, 150, 60, 0, 0, 1]\n", "positive focal lengths"),
    ("foo: [unclosed\n", "not valid YAML"),
    ("just: text\n", "no camera_matrix"),
    (OPENCV_YAML.replace("cols: 5", "cols: 3").replace(", 0.002, 0.05", ""), "has 3 values"),
    (OPENCV_YAML.replace("0.002, 0.05", "0.002,, ]"), "not a readable OpenCV calibration file"),
    ("%YAML:1.0\n---\nimage_width: 10\n", "no camera_matrix"),
])
def test_bad_calibration_is_a_clear_error_before_recording(tmp_path, content, message, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(content)
    with pytest.raises(CalibrationError, match=message):
        load_calibration_file(bad)
    out = tmp_path / "never.mcap"
    assert cli_main(["record", "synthetic:16x16", "-o", str(out), "--calibration", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and message.split()[0] in err
    assert not out.exists() and not partial_path_for(out).exists()


def test_calibration_for_other_aspect_ratio_fails_before_writing(tmp_path):
    ros = tmp_path / "ros.yaml"
    ros.write_text(ROS_YAML)  # 160x120 (4:3)
    out = tmp_path / "wide.mcap"
    with pytest.raises(CalibrationError, match="different aspect ratio"):
        record(SyntheticSource(64, 16, frames=3), RecordOptions(output=out, calibration_file=load_calibration_file(ros),
                                                                status=False))
    assert not out.exists()


def test_missing_calibration_file(tmp_path, capsys):
    assert cli_main(["record", "synthetic", "-o", str(tmp_path / "x.mcap"),
                     "--calibration", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml: no such calibration file" in capsys.readouterr().err


# --- signals ---------------------------------------------------------------------------------------------
def _start_recorder(args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "scenevggt", "record", *args], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=hear_ctrl_c)


def _wait_for_frames(proc: subprocess.Popen, flushed_at_least: int, timeout: float = 30.0) -> int:
    """Read status lines until the recorder reports `flushed_at_least` flushed frames; returns that count."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        if "flushed=" in line:
            n = int(line.split("flushed=")[1].split()[0])
            if n >= flushed_at_least:
                return n
    proc.kill()
    pytest.fail(f"recorder never reported {flushed_at_least} flushed frames")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_finishes_a_complete_indexed_file(tmp_path, sig, assert_valid_mcap):
    video = tmp_path / "long.avi"
    make_video(video, 400, size=(64, 48))
    out = tmp_path / "sig.mcap"
    proc = _start_recorder([str(video), "-o", str(out), "--fps", "40"])
    _wait_for_frames(proc, 12)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert f"stopped by {sig.name}" in err
    assert out.is_file() and not partial_path_for(out).exists()
    if sig == signal.SIGINT:
        assert_valid_mcap(out)
    f = McapFile(out)
    assert f.has_summary and not f.truncated
    stamps = color_stamps(out)
    assert 12 <= len(stamps) < 400
    assert stamps == [int(round(i * 1000.0 / FPS * 1e6)) for i in range(len(stamps))]  # no gap, no drop
    assert f.metadata()[T.RECORDER_STATS_METADATA]["end_reason"] == f"stopped by {sig.name}"
