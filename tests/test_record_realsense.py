"""RealSense source against a stand-in `pyrealsense2` module (the real one is an optional extra)."""

from __future__ import annotations

import sys
import types
from enum import Enum

import numpy as np
import pytest

from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.reader import McapFile
from recorders.errors import SourceError
from recorders.recorder import RecordOptions, record
from recorders.source import open_source
from scenevggt.cli import main as cli_main

W, H = 32, 24
SCALE = 0.0010000000474974513  # what D4xx cameras report (float32 of 1 mm)


def fake_pyrealsense2(frames: int, domain: str = "global_time", scale: float = SCALE, start_ms: float = 1.7e12):
    rs = types.ModuleType("pyrealsense2")
    rs.stream = Enum("stream", "color depth")
    rs.format = Enum("format", "rgb8 z16")
    rs.camera_info = Enum("camera_info", "name serial_number")
    rs.timestamp_domain = Enum("timestamp_domain", "hardware_clock system_time global_time")
    rs.distortion = Enum("distortion", "brown_conrady inverse_brown_conrady none")
    state = {"k": 0, "enabled": []}

    class Intr:
        width, height, fx, fy, ppx, ppy = W, H, 25.5, 26.0, 15.25, 11.75
        model = rs.distortion.inverse_brown_conrady
        coeffs = [0.01, -0.02, 0.0, 0.0, 0.003]

    class Frame:
        def __init__(self, data, t_ms):
            self._data, self._t = data, t_ms

        def get_data(self):
            return self._data

        def get_timestamp(self):
            return self._t

        def get_frame_timestamp_domain(self):
            return getattr(rs.timestamp_domain, domain)

        def __bool__(self):
            return True

    class FrameSet:
        def __init__(self, k):
            t = start_ms + k * 1000.0 / 30
            rgb = np.full((H, W, 3), k, dtype=np.uint8)
            depth = np.full((H, W), 1000 + k, dtype=np.uint16)
            depth[0, :] = 0
            self.color, self.depth = Frame(rgb, t), Frame(depth, t + 0.2)

        def get_color_frame(self):
            return self.color

        def get_depth_frame(self):
            return self.depth

    class Device:
        def get_info(self, what):
            return {rs.camera_info.name: "Intel RealSense D435", rs.camera_info.serial_number: "123456"}[what]

        def first_depth_sensor(self):
            return types.SimpleNamespace(get_depth_scale=lambda: scale)

    class Profile:
        def get_device(self):
            return Device()

        def get_stream(self, which):
            assert which == rs.stream.color
            return types.SimpleNamespace(as_video_stream_profile=lambda: types.SimpleNamespace(
                get_intrinsics=lambda: Intr()))

    class config:
        def enable_stream(self, stream, w, h, fmt, fps):
            state["enabled"].append((stream.name, w, h, fmt.name, fps))

        def enable_device(self, serial):
            state["serial"] = serial

    class pipeline:
        def start(self, cfg):
            return Profile()

        def wait_for_frames(self, timeout_ms=5000):
            if state["k"] >= frames:
                raise RuntimeError("Frame didn't arrive within 5000")
            state["k"] += 1
            return FrameSet(state["k"] - 1)

        def stop(self):
            state["stopped"] = True

    class align:
        def __init__(self, to):
            assert to == rs.stream.color

        def process(self, frameset):
            return frameset

    rs.config, rs.pipeline, rs.align = config, pipeline, align
    return rs, state


def test_missing_pyrealsense2_is_a_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import fails as if not installed
    with pytest.raises(SourceError, match=r"pyrealsense2 package, which is not installed: pip install"):
        open_source("realsense")
    out = tmp_path / "rs.mcap"
    assert cli_main(["record", "realsense", "-o", str(out)]) == 2
    assert "scenevggt[realsense]" in capsys.readouterr().err and not out.exists()


def test_realsense_colour_aligned_depth_intrinsics_and_device_time(monkeypatch, tmp_path):
    rs, state = fake_pyrealsense2(frames=6)
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    source = open_source("realsense:123456", fps=30)
    assert state["serial"] == "123456"
    assert ("color", 640, 480, "rgb8", 30) in state["enabled"] and ("depth", 640, 480, "z16", 30) in state["enabled"]
    out = tmp_path / "rs.mcap"
    report = record(source, RecordOptions(output=out, status=False))
    # the device stopped delivering after 6 frames: a clean end with the reason
    assert report.frames == 6 and report.end_reason == "source failed" and "disconnected" in report.failure
    assert state["stopped"]
    frames = list(FrameSource(out))
    assert len(frames) == 6
    f = frames[2]
    intr = f.intrinsics
    assert (intr.fx, intr.fy, intr.cx, intr.cy, intr.distortion_model) == (25.5, 26.0, 15.25, 11.75, "plumb_bob")
    assert intr.distortion == (0.01, -0.02, 0.0, 0.0, 0.003)
    np.testing.assert_array_equal(f.rgb, np.full((H, W, 3), 2, np.uint8))
    # global-time domain: device stamps are already Unix ms
    assert f.timestamp_ns == int(round((1.7e12 + 2 * 1000.0 / 30) * 1e6))
    assert np.all(np.isnan(f.depth[0])) and np.allclose(f.depth[1:], 1.002)
    depth_msg = next(McapFile(out).messages([T.DEPTH_IMAGE])).message
    assert depth_msg.encoding == "16UC1"  # 1 mm units are stored as-is
    meta = McapFile(out).metadata()
    rec = meta[T.RECORDER_METADATA]
    assert rec["device"] == "Intel RealSense D435 123456" and rec["calibration_source"] == "device"
    assert rec["source_timestamp_domain"] == "global_time" and rec["clock"] == "device"
    assert meta[T.RECORDING_METADATA]["depth_registered"] == "true"


def test_realsense_hardware_clock_is_mapped_once_and_other_units_are_metres(monkeypatch, tmp_path):
    rs, _ = fake_pyrealsense2(frames=4, domain="hardware_clock", scale=0.00025, start_ms=5000.0)
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    out = tmp_path / "rs.mcap"
    record(open_source("realsense"), RecordOptions(output=out, status=False))
    stamps = [m.log_time_ns for m in McapFile(out).messages([T.COLOR_IMAGE])]
    assert stamps[0] > 1_600_000_000 * 10**9  # mapped to Unix time
    assert np.allclose(np.diff(stamps), 1e9 / 30, atol=1)  # the device's spacing, not the host's
    msg = next(McapFile(out).messages([T.DEPTH_IMAGE])).message
    assert msg.encoding == "32FC1"
    frame = next(iter(FrameSource(out)))
    assert np.allclose(frame.depth[1:], 1000 * 0.00025)
