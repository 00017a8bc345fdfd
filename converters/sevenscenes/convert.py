"""7-Scenes sequence -> MCAP: colour passed through, depth as 16UC1 millimetres, poses orthonormalised.

7-Scenes has no timestamps: they are synthesised from the frame index at 30 Hz (frame i at i/30 s from
t=0) and the metadata says so. Depth is millimetres; 65535 and 0 mean "no data" and are stored as 0 (the
16UC1 convention). RGB and depth are not registered; like the SLAM papers we give both the same
intrinsics (585/585/320/240 by default), and the metadata records depth_registered=false.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from data_schemas import metadata as M
from data_schemas.transforms import orthonormalize
from data_schemas.errors import InputError

from ..common import CONVERTER_VERSION, ConversionReport
from ..recording import ColorSource, DepthSource, PoseSample, RecordingPlan, write_recording
from .layout import list_frames, parse_intrinsics, read_pose, resolve_sequence

FRAME_RATE_HZ = 30
INVALID_DEPTH = 65535


@dataclass
class SevenScenesOptions:
    sequence: str | None = None
    intrinsics: str | None = None  # "fx,fy,cx,cy" or a K file
    verify: bool = True
    compression: str = "lz4"
    force: bool = False
    workers: int | None = None


def frame_time_ns(index: int) -> int:
    """index / 30 Hz in integer nanoseconds, rounded half up (exact, no float)."""
    return (index * 1_000_000_000 * 2 + FRAME_RATE_HZ) // (2 * FRAME_RATE_HZ)


# Largest entry-wise change orthonormalising may make. The 7-Scenes poses in the fixtures need at most 5.6e-5
# (KinectFusion's float drift); a scaled or sheared matrix needs far more and would silently become a
# different rotation, so it is refused instead.
MAX_ROTATION_CORRECTION = 1e-3


def clean_depth(raw: np.ndarray) -> np.ndarray:
    """uint16 mm with 65535 (no data) -> 0, the 16UC1 invalid value."""
    depth = raw.copy()
    depth[depth == INVALID_DEPTH] = 0
    return depth


def camera_pose(path: Path) -> np.ndarray | None:
    """Orthonormalised camera-to-world, or None for a non-finite pose (KinectFusion tracking loss)."""
    T = read_pose(path)
    if not np.all(np.isfinite(T)):
        return None
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=1e-6):
        raise InputError(f"{path}: last row is {T[3].tolist()}, expected [0, 0, 0, 1]")
    R = T[:3, :3]
    det = float(np.linalg.det(R))
    if det <= 0:
        raise InputError(f"{path}: rotation part is not a rotation (det {det:.3f}: a reflection or degenerate)")
    nearest = orthonormalize(R)
    correction = float(np.abs(R - nearest).max())
    if correction > MAX_ROTATION_CORRECTION:
        raise InputError(f"{path}: rotation part is not a rotation (the nearest rotation differs by up to "
                         f"{correction:.3g} per entry, more than the {MAX_ROTATION_CORRECTION:g} KinectFusion drift "
                         f"explains: scaled or sheared)")
    out = np.eye(4)
    out[:3, :3] = nearest
    out[:3, 3] = T[:3, 3]
    return out


def convert_sevenscenes(src: Path, output: Path, options: SevenScenesOptions | None = None) -> ConversionReport:
    options = options or SevenScenesOptions()
    report = ConversionReport(output=Path(output))
    seq = resolve_sequence(Path(src), options.sequence)
    frames, notes = list_frames(seq)
    intr, camera_model = parse_intrinsics(options.intrinsics)
    colors, depths, poses = [], [], []
    invalid_poses = 0
    for f in frames:
        t = frame_time_ns(f.index)
        colors.append(ColorSource(t, f.color, str(f.color)))
        depths.append(DepthSource(t, f.depth, str(f.depth), color_label=str(f.color)))
        T = camera_pose(f.pose)
        if T is None:
            invalid_poses += 1
            continue
        poses.append(PoseSample(t, T))
    if invalid_poses:
        notes.append(f"{invalid_poses} poses are not finite (tracking lost): those frames have no ground truth")
    scene = seq.resolve().parent.name
    metadata = M.recording_metadata(**{
        M.SOURCE_FORMAT: "7scenes", M.DATASET: "Microsoft 7-Scenes", M.SEQUENCE: f"{scene}/{seq.resolve().name}",
        M.SOURCE_NAME: seq.resolve().name, M.CONVERTER: "converters.sevenscenes",
        M.CONVERTER_VERSION: CONVERTER_VERSION, M.DEPTH_UNITS: M.DEPTH_UNITS_MILLIMETRES, M.DEPTH_ENCODING: "16UC1",
        M.DEPTH_INVALID: "0", M.DEPTH_REGISTERED: False, M.CAMERA_MODEL: camera_model,
        M.DISTORTION_MODEL: intr.distortion_model, M.TIME_SOURCE: M.TIME_SOURCE_SYNTHESISED,
        M.TIME_SYNTHESIS: f"frame_index / {FRAME_RATE_HZ} Hz from t=0 (7-Scenes has no timestamps)",
        M.ASSOCIATION_MAX_DT_S: "0.02", M.UNPAIRED_COLOR: "kept", M.HAS_GROUNDTRUTH: bool(poses), M.HAS_IMU: False,
        M.COLOR_FRAMES: len(colors), M.DEPTH_FRAMES: len(depths), M.PAIRED_FRAMES: len(depths),
    })
    plan = RecordingPlan(color=colors, depth=depths, color_intrinsics=intr, depth_intrinsics=intr,
                         depth_encoding="16UC1", depth_convert=clean_depth, metadata=metadata, poses=poses,
                         depth_channel_metadata={"units": "millimetres", "encoding": "16UC1", "invalid": "0",
                                                 "source_invalid": "0, 65535"})
    stats = write_recording(plan, Path(output), force=options.force, compression=options.compression,
                            verify=options.verify, workers=options.workers, desc="7scenes")
    report.frames, report.pairs = stats.color, stats.depth
    report.duration_s = stats.duration_s
    report.notes = notes + stats.notes + [f"timestamps synthesised at {FRAME_RATE_HZ} Hz from the frame index",
                                          f"ground truth {stats.poses} poses (orthonormalised), camera {camera_model}"]
    return report.finish()
