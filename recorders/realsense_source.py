"""Intel RealSense RGB-D camera through `pyrealsense2` (optional extra: `pip install scenevggt[realsense]`).

Colour as rgb8, depth as z16 aligned to the colour image (`rs.align`), so one set of intrinsics (the
colour stream's, read from the device) serves both. Depth stays in device counts (`depth_units_m` =
the sensor's depth scale) so it is stored losslessly. Stamps are the device's frame timestamps: in
global / system-time domains they already are Unix milliseconds; a hardware clock is mapped once.
"""

from __future__ import annotations

import importlib

import numpy as np

from data_schemas.records import CameraIntrinsics

from .clock import DeviceClock
from .errors import SourceError
from .frames import CapturedFrame, SourceInfo

INSTALL_HINT = "pip install 'scenevggt[realsense]' (or pip install pyrealsense2)"
WAIT_TIMEOUT_MS = 5000

# RealSense distortion models -> the names Foxglove / ROS use
_DISTORTION = {"brown_conrady": "plumb_bob", "modified_brown_conrady": "plumb_bob",
               "inverse_brown_conrady": "plumb_bob", "none": "plumb_bob", "kannala_brandt4": "equidistant"}


def import_pyrealsense2():
    """Imported only when a RealSense source is asked for; a clear error when it is not installed."""
    try:
        return importlib.import_module("pyrealsense2")
    except ImportError:
        raise SourceError(f"SOURCE realsense needs the pyrealsense2 package, which is not installed: "
                          f"{INSTALL_HINT}") from None


def intrinsics_from_device(intr, rs) -> CameraIntrinsics:
    model = str(getattr(intr, "model", "none")).rsplit(".", 1)[-1]
    coeffs = tuple(float(c) for c in getattr(intr, "coeffs", ()))
    name = _DISTORTION.get(model, "plumb_bob")
    if name == "equidistant":
        coeffs = coeffs[:4]
    return CameraIntrinsics(int(intr.width), int(intr.height), float(intr.fx), float(intr.fy), float(intr.ppx),
                            float(intr.ppy), name, coeffs or (0.0,) * 5)


class RealSenseSource:
    def __init__(self, *, serial: str | None = None, width: int = 640, height: int = 480, fps: int = 30) -> None:
        rs = import_pyrealsense2()
        self._rs = rs
        self._pipeline = rs.pipeline()
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        try:
            profile = self._pipeline.start(config)
        except RuntimeError as exc:
            raise SourceError(f"realsense{':' + serial if serial else ''}: cannot start {width}x{height}@{fps} "
                              f"colour+depth ({exc})") from None
        device = profile.get_device()
        self._depth_scale = float(device.first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        color_profile = profile.get_stream(rs.stream.color).as_video_stream_profile()
        intr = intrinsics_from_device(color_profile.get_intrinsics(), rs)
        name = device.get_info(rs.camera_info.name)
        serial_no = device.get_info(rs.camera_info.serial_number)
        self._clock: DeviceClock | None = None
        self.info = SourceInfo(kind="realsense", device=f"{name} {serial_no}", width=intr.width, height=intr.height,
                               fps=float(fps), clock="device", live=True, intrinsics=intr, depth_registered=True,
                               extra={"depth_scale_m": repr(self._depth_scale)})

    def _stamp(self, frame) -> int:
        rs = self._rs
        if self._clock is None:
            domain = frame.get_frame_timestamp_domain()
            system = domain in (rs.timestamp_domain.global_time, rs.timestamp_domain.system_time)
            self._clock = DeviceClock(system_epoch=system)
            self.info.extra["timestamp_domain"] = str(domain).rsplit(".", 1)[-1]
        return self._clock.to_unix_ns(int(round(float(frame.get_timestamp()) * 1e6)))

    def read(self) -> CapturedFrame | None:
        try:
            frames = self._pipeline.wait_for_frames(WAIT_TIMEOUT_MS)
        except RuntimeError as exc:
            raise SourceError(f"realsense ({self.info.device}): no frames ({exc}); device disconnected?") from None
        aligned = self._align.process(frames)
        color = aligned.get_color_frame()
        depth = aligned.get_depth_frame()
        if not color or not depth:
            raise SourceError(f"realsense ({self.info.device}): frame set without colour or depth")
        t = self._stamp(color)
        rgb = np.asanyarray(color.get_data()).copy()
        d = np.asanyarray(depth.get_data()).astype(np.uint16, copy=True)
        return CapturedFrame(timestamp_ns=t, rgb=rgb, depth=d, depth_units_m=self._depth_scale, depth_timestamp_ns=t)

    def close(self) -> None:
        try:
            self._pipeline.stop()
        except RuntimeError:
            pass
