"""Write the synthetic recording as a TUM RGB-D sequence folder, so the TUM converter meets known answers.

Layout (as the TUM .tgz releases): rgb/<stamp>.png (8-bit RGB), depth/<stamp>.png (16-bit, metres x 5000,
0 = no data), rgb.txt / depth.txt / groundtruth.txt with TUM's three header lines (stamps in seconds,
6 decimals: our stamps are whole microseconds, so they are exact; poses through the TUM writer), and `intrinsics.txt` (ours, not
TUM's): colour and depth "width height fx fy cx cy". At 4:3 sizes the intrinsics equal the ROS
defaults (525, 525, 319.5, 239.5 at 640x480) rescaled, which the TUM converter uses when a sequence
name does not say fr1/fr2/fr3. The folder is built beside the target and renamed into place at the end.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import cv2
import numpy as np

from data_schemas.errors import OutputError
from data_schemas.transforms import matrix_to_quat

from ..common import ConversionReport, progress_bar
from ..tum.lists import POSE_HEADER, write_poses
from .config import SCENE_VERSION, SynthConfig
from .generate import iter_synthetic_frames
from .write_mcap import PNG_PARAMS

TUM_DEPTH_SCALE = 5000.0
BAG_NAME = f"scenevggt_synthetic_assistive_room_v{SCENE_VERSION}.bag"  # what the list headers name as source


def tum_stamp(timestamp_ns: int) -> str:
    """Exact decimal seconds with 6 decimals (integer arithmetic, no float rounding)."""
    us = timestamp_ns // 1000
    return f"{us // 1_000_000}.{us % 1_000_000:06d}"


def tum_depth_png(depth_m: np.ndarray) -> np.ndarray:
    scaled = np.nan_to_num(depth_m, nan=0.0) * TUM_DEPTH_SCALE
    return np.clip(np.rint(scaled), 0, 65535).astype(np.uint16)


def _prepare_target(target: Path, force: bool) -> None:
    if target.exists():
        if not force:
            raise OutputError(f"{target}: output already exists (use --force to overwrite)")
        if not target.is_dir():
            raise OutputError(f"{target}: exists and is not a folder")
        if any(target.iterdir()) and not (target / "rgb.txt").is_file():
            raise OutputError(f"{target}: not empty and not a TUM folder (no rgb.txt): refusing to replace it")
    if not target.parent.is_dir():
        raise OutputError(f"{target}: output folder {target.parent} does not exist")


def generate_synthetic_tum(path: str | os.PathLike, config: SynthConfig = SynthConfig(),
                           force: bool = False, threads: int = 0) -> ConversionReport:
    target = Path(path)
    _prepare_target(target, force)
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    report = ConversionReport(output=target)
    bar = progress_bar(config.frames, "synth tum")
    try:
        (work / "rgb").mkdir()
        (work / "depth").mkdir()
        rgb_lines = ["# color images", f"# file: '{BAG_NAME}'", "# timestamp filename"]
        depth_lines = ["# depth maps", f"# file: '{BAG_NAME}'", "# timestamp filename"]
        gt_stamps, gt_positions, gt_quats = [], [], []
        intr = dintr = None
        frames = pairs = 0
        for frame in iter_synthetic_frames(config, threads=threads):
            bar.update(1)
            if frame.depth is None and config.drop_unpaired:
                continue
            stamp = tum_stamp(frame.timestamp_ns)
            if not cv2.imwrite(str(work / "rgb" / f"{stamp}.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR),
                               PNG_PARAMS):  # False, not an exception
                raise OutputError(f"{target}: cannot write rgb/{stamp}.png (disk full or not writable)")
            rgb_lines.append(f"{stamp} rgb/{stamp}.png")
            frames += 1
            if frame.depth is not None:  # depth at its own capture time, as TUM's depth.txt
                dstamp = tum_stamp(frame.depth_timestamp_ns)
                if not cv2.imwrite(str(work / "depth" / f"{dstamp}.png"), tum_depth_png(frame.depth), PNG_PARAMS):
                    raise OutputError(f"{target}: cannot write depth/{dstamp}.png (disk full or not writable)")
                depth_lines.append(f"{dstamp} depth/{dstamp}.png")
                pairs += 1
            gt_stamps.append(stamp)
            gt_positions.append(frame.T_world_camera[:3, 3])
            gt_quats.append(matrix_to_quat(frame.T_world_camera[:3, :3]))
            intr, dintr = frame.intrinsics, frame.depth_intrinsics
        for name, lines in (("rgb.txt", rgb_lines), ("depth.txt", depth_lines)):
            (work / name).write_text("\n".join(lines) + "\n")
        write_poses(work / "groundtruth.txt", gt_stamps, gt_positions, gt_quats,
                    header=("ground truth trajectory", f"file: '{BAG_NAME}'", POSE_HEADER))
        (work / "intrinsics.txt").write_text(
            "# scenevggt synthetic scene: pinhole intrinsics, no distortion\n"
            "# camera width height fx fy cx cy\n"
            + "".join(f"{name} {c.width} {c.height} {c.fx!r} {c.fy!r} {c.cx!r} {c.cy!r}\n"
                      for name, c in (("color", intr), ("depth", dintr))))
        if target.exists():
            shutil.rmtree(target)
        os.replace(work, target)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    finally:
        bar.close()
    report.frames, report.pairs = frames, pairs
    report.duration_s = (config.timestamp_ns(config.frames - 1) - config.timestamp_ns(0)) / 1e9
    report.notes.append(f"TUM layout; convert with: scenevggt convert tum {target} -o OUT.mcap")
    return report.finish()
