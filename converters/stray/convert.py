"""Stray Scanner capture folder -> MCAP (colour as JPEG, LiDAR depth at its own resolution, poses, IMU).

The colour source is a video, so each decoded frame is re-encoded as JPEG (quality in the metadata).
Depth stays uint16 millimetres (16UC1, lossless) at 256x192 with its own calibration; confidence is a
mono8 channel beside it. Poses are ARKit's (camera-to-world), in OpenCV camera axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from converters.common import CONVERTER_VERSION, ConversionReport, progress
from converters.phone_common import (CLOCK_NOTE, CONFIDENCE_NOTE, POSE_NOTE, PhoneCaptureWriter, arkit_to_opencv,
                                     depth_mapping_note, finish_phone_report)
from data_schemas import CONTRACT_VERSION
from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.atomic import input_files
from data_schemas.records import CameraIntrinsics
from data_schemas.writer import McapWriter
from data_schemas.errors import InputError

from . import depth as D
from .camera_matrix import read_camera_matrix
from .imu import read_imu
from .odometry import Odometry, read_odometry
from .video import VideoFrames

QUATERNION_CHOICES = ("auto", "opencv", "arkit")
MAX_MISSING_VIDEO_FRAMES = 2  # the encoder may drop the last frame or two; more means a broken video


def describe_version(odo: Odometry, depth_kind: str) -> str:
    if odo.has_timestamps:
        if depth_kind == D.PNG16:
            return "2022-02 or later (odometry with timestamps, 16-bit PNG depth)"
        return "2021-08 .. 2022-02 (odometry with timestamps, .npy depth)"
    if odo.has_header:
        return "2021-03 .. 2021-08 (odometry header x..qw, no timestamps, .npy depth)"
    if depth_kind == D.NPY:
        return "2021-02-27 .. 2021-03-01 (header-less odometry, .npy depth, OpenCV-axis quaternion)"
    return "before 2021-02-27 (header-less odometry, raw ARKit quaternion)"


def quaternion_convention(odo: Odometry, depth_kind: str, choice: str) -> str:
    """Only the pre-release builds before 2021-02-27 wrote raw ARKit quaternions; they also had no .npy depth."""
    if choice not in QUATERNION_CHOICES:
        raise InputError(f"unknown quaternion convention {choice!r} (choose from {', '.join(QUATERNION_CHOICES)})")
    if choice != "auto":
        return choice
    return "arkit" if (not odo.has_header and depth_kind != D.NPY) else "opencv"


def _color_intrinsics(K: np.ndarray, row_intrinsics, width: int, height: int) -> CameraIntrinsics:
    fx, fy, cx, cy = row_intrinsics if row_intrinsics is not None else (K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    return CameraIntrinsics(width, height, float(fx), float(fy), float(cx), float(cy))


def convert_stray(source: str | Path, output: str | Path, *, force: bool = False, compression: str = "lz4",
                  verify: bool = True, jpeg_quality: int = 95, quaternion: str = "auto",
                  imu_unit: str = "auto") -> ConversionReport:
    src = Path(source)
    out = Path(output)
    if not src.is_dir():
        raise InputError(f"{src}: not a folder (a Stray Scanner capture is a folder with rgb.mp4, odometry.csv, ...)")
    if not 1 <= jpeg_quality <= 100:
        raise InputError(f"JPEG quality {jpeg_quality} is outside 1..100")
    report = ConversionReport(out)
    odo = read_odometry(src / "odometry.csv")
    K = read_camera_matrix(src / "camera_matrix.csv")
    kind = D.depth_kind(src / "depth")
    convention = quaternion_convention(odo, kind, quaternion)
    version = describe_version(odo, kind)
    imu = read_imu(src / "imu.csv", imu_unit) if (src / "imu.csv").is_file() else None
    video = VideoFrames(src / "rgb.mp4")
    try:
        if not odo.has_timestamps and video.fps <= 0:
            raise InputError(f"{src / 'rgb.mp4'}: no frame rate in the container, and odometry.csv of this version "
                             f"has no timestamps to use instead")
        first_intr = _color_intrinsics(K, odo.rows[0].intrinsics, video.width, video.height)
        if not (0 < first_intr.cx < video.width and 0 < first_intr.cy < video.height):
            raise InputError(f"{src / 'camera_matrix.csv'}: principal point ({first_intr.cx}, {first_intr.cy}) lies "
                             f"outside the {video.width}x{video.height} video it should describe")
        notes = [f"Stray Scanner version {version}", f"clock: {CLOCK_NOTE}" if odo.has_timestamps else
                 f"clock: this version wrote no timestamps; t = frame index / {video.fps:g} Hz (video rate) from 0",
                 f"colour: rgb.mp4 decoded with OpenCV, re-encoded as JPEG quality {jpeg_quality} (lossy)",
                 f"poses: {POSE_NOTE}; source quaternion in {convention} camera axes"
                 + ("" if convention == "opencv" else ", right-multiplied by diag(1,-1,-1,1)")]
        if kind == D.PACKED_RGB:
            notes.append("depth: this pre-release version packed depth into 8-bit RGB PNGs (lossy, buggy encoder); "
                         "not converted")
            report.dropped["depth (unsupported packed-RGB PNG)"] = len(odo.rows)
        if imu is not None and imu.samples:
            how = "detected from median |a|" if imu.detected else "given by --imu-unit"
            notes.append(f"imu: source accelerometer unit {imu.source_unit} ({how}, median |a| = "
                         f"{imu.median_norm:.4g}), stored in m/s^2 (g = 9.80665); CoreMotion device axes and sign")
        channel_meta = _channel_metadata(jpeg_quality, kind, imu)
        metadata = M.recording_metadata(**{
            M.SOURCE_FORMAT: "stray", M.DATASET: "Stray Scanner capture", M.SEQUENCE: src.name,
            M.SOURCE_NAME: src.name, M.CONVERTER: "converters.stray", M.CONVERTER_VERSION: CONVERTER_VERSION,
            M.CONTRACT_VERSION: CONTRACT_VERSION,
            M.DEPTH_UNITS: M.DEPTH_UNITS_MILLIMETRES if kind in (D.PNG16, D.NPY) else M.DEPTH_UNITS_NONE,
            M.DEPTH_ENCODING: "16UC1" if kind in (D.PNG16, D.NPY) else "", M.DEPTH_INVALID: "0",
            M.DEPTH_REGISTERED: "false",
            M.CAMERA_MODEL: "stray odometry.csv per-frame fx fy cx cy" if odo.rows[0].intrinsics else
            "stray camera_matrix.csv", M.DISTORTION_MODEL: "plumb_bob",
            M.TIME_SOURCE: M.TIME_SOURCE_RECORDED if odo.has_timestamps else M.TIME_SOURCE_SYNTHESISED,
            M.TIME_SYNTHESIS: None if odo.has_timestamps else
            f"frame_index / {video.fps:g} Hz (rgb.mp4 frame rate) from 0",
            M.HAS_GROUNDTRUTH: True, M.HAS_IMU: imu is not None and bool(imu.samples),
        })
        with McapWriter(out, metadata, force=force, compression=compression, channel_metadata=channel_meta,
                        inputs=input_files(src)) as mcap:
            writer = PhoneCaptureWriter(mcap)
            counts = _write_frames(src, odo, K, kind, convention, video, writer, imu, jpeg_quality, verify)
            decoded, depth_frames, confidence_frames = counts.color, counts.depth, counts.confidence
            if decoded < len(odo.rows):
                missing = len(odo.rows) - decoded
                if missing > MAX_MISSING_VIDEO_FRAMES:
                    raise InputError(f"{src / 'rgb.mp4'}: only {decoded} decodable frames for {len(odo.rows)} rows of "
                                     f"odometry.csv (corrupt or truncated video)")
                report.dropped["poses without a video frame"] = missing
            if imu is not None:
                for sample in imu.samples[counts.imu:]:
                    writer.imu(sample)
            stamps = _frame_stamps(odo, video.fps)[:decoded]
            if depth_frames and depth_frames < decoded and kind != D.PACKED_RGB:
                report.dropped["frames without depth (no sceneDepth)"] = decoded - depth_frames
            finish_phone_report(report, mcap, stamps, depth_frames=depth_frames, confidence_frames=confidence_frames,
                                notes=notes, depth_note=counts.depth_note)
    finally:
        video.close()
    return report.finish()


def _frame_stamps(odo: Odometry, fps: float) -> list[int]:
    if odo.has_timestamps:
        return [r.timestamp_ns for r in odo.rows]
    return [int(round(i * 1e9 / fps)) for i in range(len(odo.rows))]


@dataclass
class _Counts:
    color: int = 0
    depth: int = 0
    confidence: int = 0
    imu: int = 0  # IMU samples already written (interleaved with the frames)
    depth_note: str = ""


def _write_frames(src: Path, odo: Odometry, K: np.ndarray, kind: str, convention: str, video: VideoFrames,
                  writer: PhoneCaptureWriter, imu, jpeg_quality: int, verify: bool) -> _Counts:
    """Frames in order, IMU samples interleaved by time."""
    stamps = _frame_stamps(odo, video.fps)
    imu_samples = imu.samples if imu is not None else []
    counts = _Counts()
    depth_shape: tuple[int, int] | None = None
    for i, (row, bgr) in enumerate(progress(zip(odo.rows, video), total=len(odo.rows), desc="stray")):
        t = stamps[i]
        while counts.imu < len(imu_samples) and imu_samples[counts.imu].timestamp_ns <= t:
            writer.imu(imu_samples[counts.imu])
            counts.imu += 1
        color_intr = _color_intrinsics(K, row.intrinsics, video.width, video.height)
        ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if not ok:
            raise InputError(f"{video.path}: frame {i} could not be encoded as JPEG")
        if verify:
            back = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)
            if back is None or back.shape != bgr.shape:
                raise InputError(f"{video.path}: frame {i} does not survive JPEG encoding")
        depth = D.read_depth_mm(src / "depth", row.frame, kind)
        depth_intr = None
        confidence = None
        if depth is not None:
            if depth_shape is None:
                depth_shape = depth.shape
            elif depth.shape != depth_shape:
                raise InputError(f"{src / 'depth'}: frame {row.frame} is {depth.shape[1]}x{depth.shape[0]}, "
                                 f"earlier frames {depth_shape[1]}x{depth_shape[0]}")
            depth_intr = color_intr.scaled(depth.shape[1], depth.shape[0])
            counts.depth_note = depth_mapping_note(color_intr, depth_intr)
            confidence = D.read_confidence(src / "confidence", row.frame)
            if confidence is not None and confidence.shape != depth.shape:
                raise InputError(f"{src / 'confidence' / (row.frame + '.png')}: {confidence.shape[1]}x"
                                 f"{confidence.shape[0]} does not match its depth map "
                                 f"{depth.shape[1]}x{depth.shape[0]}")
        writer.calibrations(t, color_intr, depth_intr)
        writer.color(t, jpeg.tobytes(), "jpeg")
        if depth is not None:
            writer.depth_millimetres(t, depth)
            counts.depth += 1
            if confidence is not None:
                writer.confidence(t, confidence)
                counts.confidence += 1
        T_pose = row.T_world_camera()
        writer.pose(t, arkit_to_opencv(T_pose) if convention == "arkit" else T_pose)
        counts.color += 1
    return counts


def _channel_metadata(jpeg_quality: int, kind: str, imu) -> dict[str, dict[str, str]]:
    meta = {
        T.COLOR_IMAGE: {"source": "rgb.mp4 (video, decoded with OpenCV)",
                        "encoding": f"jpeg quality {jpeg_quality}, re-encoded from video frames (lossy)",
                        "clock": CLOCK_NOTE},
        T.GT_POSE: {"source": POSE_NOTE},
        T.GT_TF: {"source": POSE_NOTE},
    }
    if kind in (D.PNG16, D.NPY):
        meta[T.DEPTH_IMAGE] = {"units": "millimetres", "encoding": "16UC1", "invalid": "0",
                               "source": f"depth/*.{'png' if kind == D.PNG16 else 'npy'} (ARKit sceneDepth)",
                               "resolution": "own (LiDAR); see /camera/depth/calibration; not resampled to colour"}
        meta[T.DEPTH_CONFIDENCE] = {"values": CONFIDENCE_NOTE}
        meta[T.DEPTH_CALIBRATION] = {"derived_from": "colour K scaled to the depth size (CameraIntrinsics.scaled)"}
    if imu is not None and imu.samples:
        meta[T.IMU] = {"units": "linear_acceleration m/s^2, angular_velocity rad/s",
                       "source_unit": imu.source_unit, "axes": "CoreMotion device axes and sign, as recorded"}
    return meta
