"""Record3D `.r3d` -> MCAP: JPEG colour passed through, float32 depth (metres) at its own size, ARKit poses.

Depth keeps the orientation and resolution the file stores (dw x dh) with its own calibration (the RGB K
scaled to that size); the pipeline resamples. Poses are turned from ARKit to OpenCV camera axes.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from converters.common import CONVERTER_VERSION, ConversionReport, progress
from converters.phone_common import (CLOCK_NOTE, CONFIDENCE_NOTE, POSE_NOTE, PhoneCaptureWriter, arkit_to_opencv,
                                     depth_mapping_note, finish_phone_report, seconds_to_ns)
from data_schemas import CONTRACT_VERSION
from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.atomic import input_files
from data_schemas.records import CameraIntrinsics
from data_schemas.transforms import pose_matrix
from data_schemas.writer import McapWriter
from data_schemas.errors import InputError

from .archive import R3DArchive


def _decode_size(data: bytes, where: str) -> tuple[int, int]:
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{where}: not a decodable JPEG (corrupt image)")
    return img.shape[1], img.shape[0]


def _frame_times(archive: R3DArchive) -> tuple[list[int], bool]:
    """Per-frame ns and whether they were recorded (True) or made from the frame rate (False)."""
    m = archive.metadata
    n = len(archive.frames)
    if m.timestamps_s is not None and len(m.timestamps_s) >= max(archive.frames) + 1:
        where = f"{archive.path}: metadata frameTimestamps"
        stamps = [seconds_to_ns(repr(float(m.timestamps_s[i])), where) for i in archive.frames]
        if any(b <= a for a, b in zip(stamps, stamps[1:])):
            raise InputError(f"{where}: not strictly increasing")
        return stamps, True
    if not m.fps or m.fps <= 0:
        raise InputError(f"{archive.path}: metadata has neither frameTimestamps for its {n} frames nor a usable fps")
    return [int(round(i * 1e9 / m.fps)) for i in archive.frames], False


def convert_record3d(source: str | Path, output: str | Path, *, force: bool = False, compression: str = "lz4",
                     verify: bool = True) -> ConversionReport:
    src = Path(source)
    out = Path(output)
    report = ConversionReport(out)
    archive = R3DArchive(src)
    try:
        m = archive.metadata
        n = len(archive.frames)
        stamps, recorded = _frame_times(archive)
        first = archive.color(archive.frames[0])
        if first[:3] != b"\xff\xd8\xff":
            raise InputError(f"{src}: rgbd/{archive.frames[0]}.jpg is not a JPEG")
        jpeg_w, jpeg_h = _decode_size(first, f"{src}: rgbd/{archive.frames[0]}.jpg")
        color_intr = CameraIntrinsics.from_K(m.K, m.width, m.height)
        notes = [f"clock: {CLOCK_NOTE}" if recorded else
                 f"clock: the file has no per-frame timestamps; t = frame index / {m.fps:g} Hz (metadata fps) from 0",
                 "colour: the file's JPEGs, passed through unchanged",
                 f"poses: {POSE_NOTE}; source poses in ARKit camera axes, right-multiplied by diag(1,-1,-1,1)",
                 "K in the file is column-major (transposed on reading)"]
        if (jpeg_w, jpeg_h) != (m.width, m.height):
            color_intr = color_intr.scaled(jpeg_w, jpeg_h)
            notes.append(f"colour JPEGs are {jpeg_w}x{jpeg_h} while metadata w x h is {m.width}x{m.height}: "
                         f"K scaled to the JPEG size")
        depth_intr = color_intr.scaled(m.depth_width, m.depth_height)
        if abs(m.depth_width / m.depth_height - jpeg_w / jpeg_h) > 0.01 * jpeg_w / jpeg_h:
            notes.append(f"depth {m.depth_width}x{m.depth_height} and colour {jpeg_w}x{jpeg_h} have different aspect "
                         f"ratios: depth K scaled per axis")
        if m.extra:
            notes.append("other metadata: " + ", ".join(f"{k}={json_short(v)}" for k, v in sorted(m.extra.items())))
        if len(m.poses) < n:
            report.dropped["frames without a pose"] = n - len(m.poses)
        metadata = M.recording_metadata(**{
            M.SOURCE_FORMAT: "record3d", M.DATASET: "Record3D capture", M.SEQUENCE: src.stem, M.SOURCE_NAME: src.name,
            M.CONVERTER: "converters.record3d", M.CONVERTER_VERSION: CONVERTER_VERSION,
            M.CONTRACT_VERSION: CONTRACT_VERSION, M.DEPTH_UNITS: M.DEPTH_UNITS_METRES, M.DEPTH_ENCODING: "32FC1",
            M.DEPTH_INVALID: "0 or NaN", M.DEPTH_REGISTERED: False, M.CAMERA_MODEL: "record3d metadata K",
            M.DISTORTION_MODEL: "plumb_bob",
            M.TIME_SOURCE: M.TIME_SOURCE_RECORDED if recorded else M.TIME_SOURCE_SYNTHESISED,
            M.TIME_SYNTHESIS: None if recorded else f"frame_index / {m.fps:g} Hz (metadata fps) from 0",
            M.HAS_GROUNDTRUTH: True, M.HAS_IMU: False,
        })
        channel_meta = {
            T.COLOR_IMAGE: {"source": "rgbd/<i>.jpg", "encoding": "jpeg as recorded (passed through)",
                            "clock": CLOCK_NOTE if recorded else "frame index / fps"},
            T.DEPTH_IMAGE: {"units": "metres", "encoding": "32FC1", "invalid": "0 or NaN",
                            "source": "rgbd/<i>.depth (LZFSE float32)",
                            "orientation": "as stored in the file (dw x dh)",
                            "resolution": "own (LiDAR); see /camera/depth/calibration; not resampled to colour"},
            T.DEPTH_CONFIDENCE: {"values": CONFIDENCE_NOTE},
            T.DEPTH_CALIBRATION: {"derived_from": "colour K scaled to the depth size (CameraIntrinsics.scaled)"},
            T.GT_POSE: {"source": POSE_NOTE}, T.GT_TF: {"source": POSE_NOTE},
        }
        depth_frames = confidence_frames = 0
        with McapWriter(out, metadata, force=force, compression=compression, channel_metadata=channel_meta,
                        inputs=input_files(src)) as mcap:
            writer = PhoneCaptureWriter(mcap)
            for k, (index, t) in enumerate(progress(list(zip(archive.frames, stamps)), total=n, desc="record3d")):
                data = first if k == 0 else archive.color(index)
                if data[:3] != b"\xff\xd8\xff":
                    raise InputError(f"{src}: rgbd/{index}.jpg is not a JPEG")
                if verify and k > 0 and _decode_size(data, f"{src}: rgbd/{index}.jpg") != (jpeg_w, jpeg_h):
                    raise InputError(f"{src}: rgbd/{index}.jpg changes size mid-recording")
                depth = archive.depth(index)
                confidence = archive.confidence(index) if depth is not None else None
                writer.calibrations(t, color_intr, depth_intr if depth is not None else None)
                writer.color(t, data, "jpeg")
                if depth is not None:
                    writer.depth_metres(t, depth)
                    depth_frames += 1
                if confidence is not None:
                    writer.confidence(t, confidence)
                    confidence_frames += 1
                if index < len(m.poses):
                    q, tr = m.poses[index, :4], m.poses[index, 4:]
                    if not np.all(np.isfinite(m.poses[index])) or abs(np.linalg.norm(q) - 1.0) > 0.01:
                        raise InputError(f"{src}: metadata poses[{index}] is not a unit quaternion + translation")
                    writer.pose(t, arkit_to_opencv(pose_matrix(tr, q)))
            if depth_frames < n:
                report.dropped["frames without depth"] = n - depth_frames
            finish_phone_report(report, mcap, stamps, depth_frames=depth_frames, confidence_frames=confidence_frames,
                                notes=notes, depth_note=depth_mapping_note(color_intr, depth_intr))
    finally:
        archive.close()
    return report.finish()


def json_short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
