"""Write an RGB-D dataset sequence as an MCAP of the contract, every stream merged in log-time order.

Converters only describe a sequence (a `RecordingPlan`: which colour and depth files at which times, the
ground-truth poses, IMU samples, calibration, metadata); this module reads the files on a thread pool,
checks them, and writes colour, depth, calibration, ground truth and IMU messages sorted by data time, so
validators see monotonic log times. Any error aborts the writer: nothing appears at the target.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from data_schemas import topics as TOP
from data_schemas.json_messages import imu_message
from data_schemas.messages import (DEPTH_METRES, DEPTH_MILLIMETRES, calibration, compressed_image_serialized,
                                   frame_transforms, pose_in_frame, raw_image_serialized)
from data_schemas.records import CameraIntrinsics, ImuSample
from data_schemas.writer import McapWriter, SerializedMessage
from data_schemas.errors import InputError

from .common import progress_bar
from .image_files import image_size, load_color, load_depth_png, read_bytes
from .parallel import ordered_map
from .writer_thread import WriterThread

DEPTH_ENCODERS = {"32FC1": (DEPTH_METRES, np.float32), "16UC1": (DEPTH_MILLIMETRES, np.uint16)}

# Order of messages that share a log time: calibration and transforms before the data that uses them.
_RANK_CALIBRATION, _RANK_TF, _RANK_POSE, _RANK_IMU, _RANK_DEPTH, _RANK_COLOR = range(6)


@dataclass(frozen=True)
class ColorSource:
    t_ns: int
    path: Path
    label: str  # how errors name it, e.g. "SRC/rgb/1.png (rgb.txt line 4)"


@dataclass(frozen=True)
class DepthSource:
    t_ns: int
    path: Path
    label: str
    color_label: str | None = None  # its colour partner, for the size check's message


@dataclass(frozen=True)
class PoseSample:
    t_ns: int
    T_world_camera: np.ndarray  # 4x4, rotation orthonormal


@dataclass
class RecordingPlan:
    color: list[ColorSource]
    depth: list[DepthSource]
    color_intrinsics: CameraIntrinsics  # for the size the dataset documents; rescaled if the images differ
    depth_intrinsics: CameraIntrinsics | None
    depth_encoding: str  # "32FC1" (metres) or "16UC1" (millimetres)
    depth_convert: Callable[[np.ndarray], np.ndarray]  # raw uint16 PNG values -> array of depth_encoding
    metadata: dict[str, str]
    poses: list[PoseSample] = field(default_factory=list)
    imu: list[ImuSample] = field(default_factory=list)
    depth_channel_metadata: dict[str, str] = field(default_factory=dict)
    depth_frame_id: str = TOP.CAMERA_FRAME


@dataclass
class WriteStats:
    color: int = 0
    depth: int = 0
    poses: int = 0
    imu: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    image_size: tuple[int, int] = (0, 0)
    notes: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        if self.first_ns is None or self.last_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9


def _fit_intrinsics(intr: CameraIntrinsics, width: int, height: int, what: str, notes: list[str]) -> CameraIntrinsics:
    if (intr.width, intr.height) in ((width, height), (0, 0)):
        return CameraIntrinsics(width, height, intr.fx, intr.fy, intr.cx, intr.cy, intr.distortion_model,
                                intr.distortion)
    notes.append(f"{what} intrinsics are for {intr.width}x{intr.height}; rescaled to the images' {width}x{height}")
    return intr.scaled(width, height)


def write_recording(plan: RecordingPlan, output: Path, *, force: bool = False, compression: str = "lz4",
                    verify: bool = True, workers: int | None = None, desc: str = "convert") -> WriteStats:
    """Write `plan` to `output` (atomic). Raises `InputError` naming the file for any bad input."""
    if not plan.color:
        raise InputError("the sequence has no colour frames")
    if plan.depth_encoding not in DEPTH_ENCODERS:
        raise ValueError(f"depth encoding must be one of {sorted(DEPTH_ENCODERS)}")
    stats = WriteStats()
    first = plan.color[0]
    width, height = image_size(read_bytes(first.path, first.label), first.label)
    stats.image_size = (width, height)
    color_intr = _fit_intrinsics(plan.color_intrinsics, width, height, "colour", stats.notes)
    depth_intr = (_fit_intrinsics(plan.depth_intrinsics, width, height, "depth", stats.notes)
                  if plan.depth_intrinsics is not None and plan.depth else None)

    events: list[tuple[int, int, int, str, object]] = []
    for i, c in enumerate(plan.color):
        events.append((c.t_ns, _RANK_COLOR, i, "color", c))
    for i, d in enumerate(plan.depth):
        events.append((d.t_ns, _RANK_DEPTH, i, "depth", d))
    for i, p in enumerate(plan.poses):
        events.append((p.t_ns, _RANK_TF, i, "tf", p))
        events.append((p.t_ns, _RANK_POSE, i, "pose", p))
    for i, s in enumerate(plan.imu):
        events.append((s.timestamp_ns, _RANK_IMU, i, "imu", s))
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    t0 = events[0][0]
    stats.first_ns, stats.last_ns = t0, events[-1][0]
    depth_encoding, depth_dtype = DEPTH_ENCODERS[plan.depth_encoding]

    def load(event: tuple) -> object:
        t, _, _, kind, src = event
        if kind == "color":
            color = load_color(src.path, src.label, verify)
            if (color.width, color.height) != (width, height):
                raise InputError(f"{src.label}: image is {color.width}x{color.height} but the sequence's colour "
                                 f"images are {width}x{height} ({first.label})")
            # serialized here, on a decode thread, so the writer thread only writes
            return SerializedMessage(CompressedImage, compressed_image_serialized(t, TOP.CAMERA_FRAME, color.data,
                                                                                  color.fmt))
        raw = load_depth_png(src.path, src.label)
        if (raw.shape[1], raw.shape[0]) != (width, height):
            partner = f"its colour image {src.color_label}" if src.color_label else "the colour images"
            raise InputError(f"{src.label}: depth image is {raw.shape[1]}x{raw.shape[0]} but {partner} "
                             f"{'is' if src.color_label else 'are'} {width}x{height}")
        depth = np.asarray(plan.depth_convert(raw), dtype=depth_dtype)
        return SerializedMessage(RawImage, raw_image_serialized(t, plan.depth_frame_id, depth, depth_encoding))

    image_events = [e for e in events if e[3] in ("color", "depth")]
    channel_metadata = {TOP.DEPTH_IMAGE: dict(plan.depth_channel_metadata)} if plan.depth else {}
    bar = progress_bar(len(plan.color), desc)
    try:
        with McapWriter(output, plan.metadata, force=force, compression=compression,
                        channel_metadata=channel_metadata) as writer:
            writer.write(TOP.COLOR_CALIBRATION, calibration(t0, TOP.CAMERA_FRAME, color_intr), t0)
            if depth_intr is not None:
                writer.write(TOP.DEPTH_CALIBRATION, calibration(t0, plan.depth_frame_id, depth_intr), t0)
            images = ordered_map(load, image_events, workers=workers)
            try:
                with WriterThread(writer) as out:
                    for t, _, _, kind, src in events:
                        if kind == "color":
                            out.write(TOP.COLOR_IMAGE, next(images), t)
                            stats.color += 1
                            bar.update(1)
                        elif kind == "depth":
                            out.write(TOP.DEPTH_IMAGE, next(images), t)
                            stats.depth += 1
                        elif kind == "tf":
                            out.write(TOP.GT_TF, frame_transforms(t, TOP.GT_WORLD_FRAME, TOP.GT_CAMERA_FRAME,
                                                                  src.T_world_camera), t)
                        elif kind == "pose":
                            out.write(TOP.GT_POSE, pose_in_frame(t, TOP.GT_WORLD_FRAME, src.T_world_camera), t)
                            stats.poses += 1
                        else:
                            out.write(TOP.IMU, imu_message(src), t)
                            stats.imu += 1
            finally:
                images.close()  # stop the reader threads before the writer commits or aborts
    finally:
        bar.close()
    return stats
