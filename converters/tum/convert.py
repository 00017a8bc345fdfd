"""TUM RGB-D folder -> MCAP: colour passed through, depth /5000 (or --depth-scale) -> metres (32FC1), GT, IMU.

Colour and depth are paired as TUM's associate.py does (nearest stamps within `max_dt_s`, one-to-one).
Unpaired colour frames are kept colour-only unless `drop_unpaired`; depth images without a colour
partner are not written (they belong to no frame). Everything is checked before the writer opens, except
image contents, which are checked while writing (an error there aborts the output). The same layout from
another camera works too: give its depth scale, intrinsics (or calibration file) and, when the first
column holds intervals, a frame rate; the converter says which intrinsics it used and why, and warns when
the depth looks implausible for the scale.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from data_schemas import metadata as M
from data_schemas.association import associate
from data_schemas.records import ImuSample
from data_schemas.transforms import pose_matrix
from data_schemas.errors import InputError

from ..common import CONVERTER_VERSION, ConversionReport
from ..recording import ColorSource, DepthSource, PoseSample, RecordingPlan, write_recording
from .depth_scale import TUM_DEPTH_SCALE, depth_scale_warning, median_raw_depth
from .cameras import TUM_KINECTS, TUM_READOUT_S
from .intrinsics import choose_intrinsics
from .lists import ListEntry, numbers, read_list, read_poses, sequence_from_header

DEPTH_FACTOR = TUM_DEPTH_SCALE  # TUM depth PNG value per metre
DEFAULT_MAX_DT_S = 0.02


@dataclass
class TumOptions:
    max_dt_s: float = DEFAULT_MAX_DT_S
    drop_unpaired: bool = False
    camera: str | None = None  # fr1 | fr2 | fr3 | ros; None = from the sequence name
    verify: bool = True
    compression: str = "lz4"
    force: bool = False
    workers: int | None = None
    depth_scale: float = DEPTH_FACTOR  # depth PNG units per metre (1000 for millimetres, e.g. RealSense)
    intrinsics: str | None = None  # "fx,fy,cx,cy[,w,h]"
    calibration: Path | None = None  # OpenCV / ROS camera_info YAML
    fps: float | None = None  # number rgb.txt / depth.txt rows at this rate instead of reading their times
    # the colour camera's rolling-shutter readout in seconds (0: global shutter); None: TUM_READOUT_S for the TUM
    # Kinects (fr1/fr2/fr3), 0 (not known) for any other camera, the ROS-default guess included
    readout_s: float | None = None


@dataclass
class TumSequence:
    """What the lists say, before any image is read."""

    plan: RecordingPlan
    pairs: int
    dropped: dict[str, int]
    notes: list[str]
    announcements: list[str] = field(default_factory=list)  # said before the long work: intrinsics, warnings


def depth_to_metres(raw: np.ndarray, scale: float = DEPTH_FACTOR) -> np.ndarray:
    """TUM's x5000 (or x`scale`) integers -> float32 metres; 0 (no data) -> NaN, as REP 118 wants."""
    depth = np.divide(raw, np.float32(scale), dtype=np.float32)  # one pass, no float copy of raw
    depth[raw == 0] = np.nan
    return depth


def _image(src: Path, entry: ListEntry, list_name: str) -> tuple[Path, str]:
    rel = entry.values[0]
    path = src / rel
    label = f"{path} ({list_name} line {entry.line})"
    if not path.is_file():
        raise InputError(f"{src / list_name}:{entry.line}: {rel}: no such file")
    return path, label


def plan_tum(src: Path, options: TumOptions) -> TumSequence:
    src = Path(src)
    if not src.is_dir():
        raise InputError(f"{src}: no such folder (expected a TUM RGB-D sequence folder with rgb.txt and depth.txt)")
    if not options.max_dt_s > 0:
        raise InputError(f"--max-dt must be positive, got {options.max_dt_s}")
    if not (options.depth_scale > 0 and np.isfinite(options.depth_scale)):
        raise InputError(f"--depth-scale must be a positive number of depth units per metre, got {options.depth_scale}")
    if options.fps is not None and not (options.fps > 0 and np.isfinite(options.fps)):
        raise InputError(f"--fps must be positive, got {options.fps}")
    rgb = read_list(src / "rgb.txt", ("filename",), fps=options.fps)
    depth = read_list(src / "depth.txt", ("filename",), fps=options.fps)
    if not rgb.entries:
        raise InputError(f"{src / 'rgb.txt'}: lists no colour images (empty sequence)")
    gt_path, imu_path = src / "groundtruth.txt", src / "accelerometer.txt"
    gt = read_poses(gt_path) if gt_path.exists() else None
    imu = read_list(imu_path, ("ax", "ay", "az")) if imu_path.exists() else None
    notes: list[str] = []

    max_dt_ns = int(round(options.max_dt_s * 1e9))
    color_ns = np.array([e.stamp_ns for e in rgb.entries], dtype=np.int64)
    depth_ns = np.array([e.stamp_ns for e in depth.entries], dtype=np.int64)
    pairs = associate(color_ns, depth_ns, max_dt_ns)
    partner = dict(pairs)

    colors: list[ColorSource] = []
    depths: list[DepthSource] = []
    dropped: dict[str, int] = {}
    unpaired = len(rgb.entries) - len(pairs)
    for i, entry in enumerate(rgb.entries):
        if i not in partner and options.drop_unpaired:
            continue
        path, label = _image(src, entry, "rgb.txt")
        colors.append(ColorSource(entry.stamp_ns, path, label))
        if i in partner:
            d = depth.entries[partner[i]]
            dpath, dlabel = _image(src, d, "depth.txt")
            depths.append(DepthSource(d.stamp_ns, dpath, dlabel, color_label=label))
    if options.drop_unpaired and unpaired:
        dropped["colour without depth"] = unpaired
    elif unpaired:
        notes.append(f"{unpaired} colour frames have no depth within {options.max_dt_s} s (kept colour-only)")
    if len(depth.entries) > len(pairs):
        dropped["depth without colour"] = len(depth.entries) - len(pairs)
    if not colors:
        raise InputError(f"{src}: no colour frame has a depth partner within {options.max_dt_s} s, and "
                         f"--drop-unpaired drops the rest (empty sequence)")

    poses = [PoseSample(ns, pose_matrix(v[:3], v[3:])) for ns, v in zip(gt.stamps_ns, gt.values)] if gt else []
    samples = [ImuSample(e.stamp_ns, tuple(numbers(e, str(imu_path)))) for e in imu.entries] if imu else []
    if gt is None:
        notes.append("no groundtruth.txt: the recording has no ground truth")

    sequence = sequence_from_header(rgb.header) or src.resolve().name
    choice = choose_intrinsics(calibration=options.calibration, intrinsics=options.intrinsics,
                               camera=options.camera, names=(sequence, src.resolve().name))
    color_intr = choice.color
    announcements = [choice.announcement()]
    warning = depth_scale_warning(median_raw_depth([d.path for d in depths]), options.depth_scale)
    if warning:
        announcements.append(f"WARNING: {warning}")
    if options.fps is not None:
        notes.append(f"times rebuilt from the row order at {options.fps:g} fps (--fps): rgb.txt / depth.txt "
                     f"first columns ignored")
    readout_s = options.readout_s
    if readout_s is None:
        tum_kinect = choice.camera_model in {f"tum_{c}" for c in TUM_KINECTS}
        readout_s = TUM_READOUT_S if tum_kinect else 0.0
        if tum_kinect:
            announcements.append(f"rolling-shutter readout {TUM_READOUT_S * 1000:g} ms (TUM's Kinect, estimated on "
                                 f"fr1/rpy; --readout-ms sets it)")
    if not 0 <= readout_s <= M.MAX_READOUT_S:
        raise InputError(f"{src}: --readout-ms must be between 0 and {M.MAX_READOUT_S * 1000:g} (got {readout_s * 1000:g})")
    metadata = M.recording_metadata(**{
        M.SOURCE_FORMAT: "tum_rgbd", M.DATASET: "TUM RGB-D", M.SEQUENCE: sequence,
        M.SOURCE_NAME: src.resolve().name, M.CONVERTER: "converters.tum", M.CONVERTER_VERSION: CONVERTER_VERSION,
        M.DEPTH_UNITS: M.DEPTH_UNITS_METRES, M.DEPTH_ENCODING: "32FC1", M.DEPTH_INVALID: "nan",
        M.DEPTH_REGISTERED: True, M.CAMERA_MODEL: choice.camera_model, M.DISTORTION_MODEL: color_intr.distortion_model,
        M.TIME_SOURCE: M.TIME_SOURCE_RECORDED, M.ASSOCIATION_MAX_DT_S: repr(float(options.max_dt_s)),
        M.UNPAIRED_COLOR: "dropped" if options.drop_unpaired else "kept", M.HAS_GROUNDTRUTH: bool(poses),
        M.HAS_IMU: bool(samples), M.COLOR_FRAMES: len(colors), M.DEPTH_FRAMES: len(depths),
        M.PAIRED_FRAMES: len(depths), M.COLOR_READOUT_S: repr(float(readout_s)),
    })
    convert = depth_to_metres if options.depth_scale == DEPTH_FACTOR else \
        functools.partial(depth_to_metres, scale=options.depth_scale)
    plan = RecordingPlan(color=colors, depth=depths, color_intrinsics=color_intr, depth_intrinsics=choice.depth,
                         depth_encoding="32FC1", depth_convert=convert, metadata=metadata, poses=poses,
                         imu=samples, depth_channel_metadata={"units": "metres", "encoding": "32FC1",
                                                              "source_scale": f"value / {options.depth_scale:g}",
                                                              "invalid": "nan"})
    return TumSequence(plan, len(depths), dropped, notes, announcements)


def convert_tum(src: Path, output: Path, options: TumOptions | None = None,
                announce: Callable[[str], None] | None = None) -> ConversionReport:
    """Convert; `announce` hears the intrinsics used and any warning before the images are written."""
    options = options or TumOptions()
    report = ConversionReport(output=Path(output))
    seq = plan_tum(Path(src), options)
    for line in seq.announcements if announce else ():
        announce(line)
    stats = write_recording(seq.plan, Path(output), force=options.force, compression=options.compression,
                            verify=options.verify, workers=options.workers, desc="tum")
    report.frames, report.pairs, report.dropped = stats.color, seq.pairs, seq.dropped
    report.duration_s = stats.duration_s
    report.notes = seq.notes + seq.announcements + stats.notes + [f"ground truth {stats.poses} poses, IMU {stats.imu} samples, camera "
                                              f"{seq.plan.metadata[M.CAMERA_MODEL]}"]
    return report.finish()
