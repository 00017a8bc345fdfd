"""Finding a 7-Scenes sequence and its frames: `seq-XX/frame-XXXXXX.{color.png|color.jpg,depth.png,pose.txt}`.

SRC is a sequence folder, or a scene folder together with a sequence number. Every colour frame needs its
depth and pose file; a missing one is an error naming it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from data_schemas.records import CameraIntrinsics
from data_schemas.errors import InputError

_COLOR = re.compile(r"^frame-(\d{6})\.color\.(png|jpg)$")
_SEQ = re.compile(r"^seq-(\d+)$")

WIDTH, HEIGHT = 640, 480
DEFAULT_INTRINSICS = CameraIntrinsics(WIDTH, HEIGHT, 585.0, 585.0, 320.0, 240.0)  # KinectFusion depth defaults


@dataclass(frozen=True)
class SevenScenesFrame:
    index: int
    color: Path
    depth: Path
    pose: Path


def resolve_sequence(src: Path, sequence: str | None) -> Path:
    """The seq-XX folder: SRC itself, or SRC/seq-XX for `--sequence XX` (1, 01 or seq-01)."""
    src = Path(src)
    if not src.is_dir():
        raise InputError(f"{src}: no such folder (expected a 7-Scenes seq-XX folder or a scene folder)")
    if sequence is not None:
        name = sequence if sequence.startswith("seq-") else None
        if name is None:
            try:
                name = f"seq-{int(sequence):02d}"
            except ValueError:
                raise InputError(f"--sequence {sequence!r}: expected a number like 1 or a name like seq-01") from None
        seq = src / name
        if not seq.is_dir():
            raise InputError(f"{seq}: no such sequence folder (the scene has: {', '.join(_sequences(src)) or 'none'})")
        return seq
    if any(_COLOR.match(p.name) for p in src.iterdir()):
        return src
    found = _sequences(src)
    if found:
        raise InputError(f"{src}: is a scene folder; choose a sequence with --sequence ({', '.join(found)})")
    raise InputError(f"{src}: no frame-XXXXXX.color.png/jpg files and no seq-XX folders (empty sequence)")


def _sequences(scene: Path) -> list[str]:
    return sorted(p.name for p in scene.iterdir() if p.is_dir() and _SEQ.match(p.name))


def list_frames(seq: Path) -> tuple[list[SevenScenesFrame], list[str]]:
    """Frames sorted by index, and notes (index gaps, PNG preferred over JPEG)."""
    by_index: dict[int, Path] = {}
    notes: list[str] = []
    for p in sorted(seq.iterdir()):
        match = _COLOR.match(p.name)
        if not match:
            continue
        index = int(match.group(1))
        if index in by_index:
            if p.suffix == ".png":
                by_index[index] = p
            notes.append(f"frame {index:06d} has both PNG and JPEG colour; using the PNG")
            continue
        by_index[index] = p
    if not by_index:
        raise InputError(f"{seq}: no frame-XXXXXX.color.png/jpg files (empty sequence)")
    frames = []
    for index in sorted(by_index):
        stem = seq / f"frame-{index:06d}"
        depth, pose = Path(f"{stem}.depth.png"), Path(f"{stem}.pose.txt")
        for need in (depth, pose):
            if not need.is_file():
                raise InputError(f"{need}: no such file (colour {by_index[index].name} has no partner)")
        frames.append(SevenScenesFrame(index, by_index[index], depth, pose))
    indices = [f.index for f in frames]
    missing = (indices[-1] - indices[0] + 1) - len(indices)
    if missing:
        notes.append(f"{missing} frame indices missing between {indices[0]} and {indices[-1]} (timestamps keep "
                     f"the gaps)")
    return frames, notes


def read_pose(path: Path) -> np.ndarray:
    """4x4 camera-to-world from pose.txt (rotation not yet orthonormalised).

    Values may be separated by whitespace or commas (7-Scenes-style datasets such as vReLoc use commas).
    """
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").replace(",", " ").splitlines()
        values = np.loadtxt(lines, dtype=np.float64, ndmin=2)
    except (ValueError, OSError) as exc:
        raise InputError(f"{path}: not a 4x4 pose matrix ({exc})") from None
    if values.shape != (4, 4):
        raise InputError(f"{path}: expected a 4x4 pose matrix, found shape {values.shape[0]}x{values.shape[1]}")
    return values


def parse_intrinsics(spec: str | None) -> tuple[CameraIntrinsics, str]:
    """`fx,fy,cx,cy` or a file with a 3x3 K (like camera-intrinsics.txt); default 585/585/320/240."""
    if spec is None:
        return DEFAULT_INTRINSICS, "7scenes_default"
    parts = spec.split(",")
    if len(parts) == 4:
        try:
            fx, fy, cx, cy = (float(v) for v in parts)
        except ValueError:
            raise InputError(f"--intrinsics {spec!r}: expected fx,fy,cx,cy numbers or a K file") from None
        return CameraIntrinsics(WIDTH, HEIGHT, fx, fy, cx, cy), "user"
    path = Path(spec)
    if not path.is_file():
        raise InputError(f"--intrinsics {spec}: no such file (give fx,fy,cx,cy or a file with a 3x3 K matrix)")
    try:
        K = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: not a 3x3 intrinsics matrix ({exc})") from None
    if K.shape != (3, 3):
        raise InputError(f"{path}: expected a 3x3 intrinsics matrix, found shape {K.shape[0]}x{K.shape[1]}")
    return CameraIntrinsics(WIDTH, HEIGHT, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])), "user"
