"""What the iOS (ARKit) capture converters share: axis conventions, the uptime clock, and the MCAP writes.

ARKit poses are camera-to-world with OpenGL camera axes (x right, y up, z backward); the contract wants
OpenCV axes (x right, y down, z forward): right-multiply by diag(1, -1, -1, 1), translation unchanged.
LiDAR depth is stored at its own resolution with its own calibration; the pipeline resamples it.
"""

from __future__ import annotations

from decimal import Decimal, InvalidOperation

import numpy as np

from converters.common import ConversionReport
from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.json_messages import imu_message
from data_schemas.messages import (CONFIDENCE_ENCODING, calibration, compressed_image, depth_image_metres,
                                   depth_image_millimetres, frame_transforms, pose_in_frame, raw_image)
from data_schemas.records import CameraIntrinsics, ImuSample
from data_schemas.writer import McapWriter

ARKIT_TO_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])
STANDARD_GRAVITY = 9.80665  # m/s^2 per g (CoreMotion reports acceleration in units of g)

CLOCK_NOTE = ("device uptime (seconds since the phone booted, ARFrame/CoreMotion timestamp) converted to ns; "
              "not Unix time")
CONFIDENCE_NOTE = ("ARKit depth confidence per depth pixel: 0 low, 1 medium, 2 high; low-confidence depth is kept "
                   "in the depth channel, not dropped")
POSE_NOTE = ("ARKit visual-inertial odometry (the device's own estimate, not motion-capture ground truth), "
             "T_world_camera, OpenCV camera axes, ARKit world (y up, origin at session start)")


def arkit_to_opencv(T_world_arkit_camera: np.ndarray) -> np.ndarray:
    """Camera-to-world with OpenGL/ARKit camera axes -> the same pose with OpenCV camera axes."""
    return np.asarray(T_world_arkit_camera, dtype=np.float64) @ ARKIT_TO_OPENCV


def seconds_to_ns(text: str | float, where: str) -> int:
    """Exact seconds -> integer ns (decimal text keeps every printed digit; no float rounding)."""
    try:
        value = Decimal(str(text).strip())
    except InvalidOperation:
        raise ValueError(f"{where}: {text!r} is not a number of seconds") from None
    if not value.is_finite() or value < 0:
        raise ValueError(f"{where}: {text!r} is not a valid timestamp")
    return int((value * 1_000_000_000).to_integral_value())


def depth_mapping_note(color: CameraIntrinsics, depth: CameraIntrinsics) -> str:
    """How a depth pixel maps to the colour image (same optical centre, same field of view, other size)."""
    sx, sy = color.width / depth.width, color.height / depth.height
    return (f"depth {depth.width}x{depth.height} and colour {color.width}x{color.height} share the optical centre and "
            f"field of view (identity extrinsics, ARKit sceneDepth is aligned to capturedImage); depth pixel (u, v) "
            f"-> colour ((u+0.5)*{sx:.6g}-0.5, (v+0.5)*{sy:.6g}-0.5); depth K = colour K scaled by "
            f"CameraIntrinsics.scaled; the converter does not resample")


class PhoneCaptureWriter:
    """The contract channels a phone capture fills, written with the frame's capture time as log time."""

    def __init__(self, writer: McapWriter) -> None:
        self.writer = writer
        self._last_calibration: dict[str, CameraIntrinsics] = {}

    def calibrations(self, t_ns: int, color: CameraIntrinsics, depth: CameraIntrinsics | None) -> None:
        """Written at the first frame and whenever they change (not on every frame)."""
        for topic, frame_id, intr in ((T.COLOR_CALIBRATION, T.CAMERA_FRAME, color),
                                      (T.DEPTH_CALIBRATION, T.DEPTH_CAMERA_FRAME, depth)):
            if intr is not None and self._last_calibration.get(topic) != intr:
                self.writer.write(topic, calibration(t_ns, frame_id, intr), t_ns)
                self._last_calibration[topic] = intr

    def color(self, t_ns: int, data: bytes, fmt: str) -> None:
        self.writer.write(T.COLOR_IMAGE, compressed_image(t_ns, T.CAMERA_FRAME, data, fmt), t_ns)

    def depth_millimetres(self, t_ns: int, depth_mm: np.ndarray) -> None:
        self.writer.write(T.DEPTH_IMAGE, depth_image_millimetres(t_ns, T.DEPTH_CAMERA_FRAME, depth_mm), t_ns)

    def depth_metres(self, t_ns: int, depth_m: np.ndarray) -> None:
        self.writer.write(T.DEPTH_IMAGE, depth_image_metres(t_ns, T.DEPTH_CAMERA_FRAME, depth_m), t_ns)

    def confidence(self, t_ns: int, confidence: np.ndarray) -> None:
        msg = raw_image(t_ns, T.DEPTH_CAMERA_FRAME, np.asarray(confidence, dtype=np.uint8), CONFIDENCE_ENCODING)
        self.writer.write(T.DEPTH_CONFIDENCE, msg, t_ns)

    def pose(self, t_ns: int, T_world_camera: np.ndarray) -> None:
        self.writer.write(T.GT_POSE, pose_in_frame(t_ns, T.GT_WORLD_FRAME, T_world_camera), t_ns)
        self.writer.write(T.GT_TF, frame_transforms(t_ns, T.GT_WORLD_FRAME, T.GT_CAMERA_FRAME, T_world_camera), t_ns)

    def imu(self, sample: ImuSample) -> None:
        self.writer.write(T.IMU, imu_message(sample), sample.timestamp_ns)


def finish_phone_report(report: ConversionReport, mcap: McapWriter, stamps: list[int], *, depth_frames: int,
                        confidence_frames: int, notes: list[str], depth_note: str) -> None:
    """The end of a phone conversion: counts and data span into the report, frame counts and notes into the
    recording metadata (the caller has already recorded its own drops, e.g. frames without depth)."""
    frames = len(stamps)
    report.frames, report.pairs = frames, depth_frames
    report.duration_s = (stamps[-1] - stamps[0]) / 1e9 if frames > 1 else 0.0
    if confidence_frames < depth_frames:
        report.dropped["depth frames without confidence"] = depth_frames - confidence_frames
    if depth_frames:
        notes.append(f"depth: {depth_note}")
        notes.append(f"confidence: {CONFIDENCE_NOTE}")
    report.notes = notes
    mcap.metadata.update({M.COLOR_FRAMES: str(frames), M.DEPTH_FRAMES: str(depth_frames),
                          M.PAIRED_FRAMES: str(depth_frames), M.NOTES: "; ".join(notes)})
