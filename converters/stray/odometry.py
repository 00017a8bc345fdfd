"""Stray Scanner `odometry.csv`: every layout the app has written, one pose per saved ARFrame.

Layouts (from the app's git history):
- Feb 2021 pre-release: no header, `x, y, z, qx, qy, qz, qw`. Until 2021-02-27 the quaternion is raw ARKit
  (camera y up, z backward); from 2021-02-27 it is already turned to OpenCV camera axes (q_WA * (1,0,0,0)).
- Mar 2021: header `x, y, z, qx, qy, qz, qw`, no timestamps (OpenCV axes).
- Aug 2021 onwards: header `timestamp, frame, x, y, z, qx, qy, qz, qw` (uptime seconds, 6-digit frame name).
  Some builds append more columns (for example fx, fy, cx, cy): they are accepted; fx fy cx cy are used.
The separator is ", " (comma and space).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from converters.phone_common import seconds_to_ns
from data_schemas.transforms import pose_matrix
from data_schemas.errors import InputError

POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
INTRINSIC_COLUMNS = ("fx", "fy", "cx", "cy")


@dataclass(frozen=True)
class OdometryRow:
    timestamp_ns: int | None  # None in layouts without a timestamp column
    frame: str  # name of the depth / confidence files, e.g. "000005"
    translation: np.ndarray  # (3,) metres, ARKit world
    quaternion: np.ndarray  # (4,) x, y, z, w as written (normalised)
    intrinsics: tuple[float, float, float, float] | None = None  # fx, fy, cx, cy at full colour resolution

    def T_world_camera(self) -> np.ndarray:
        """The pose as written (the caller knows whether its camera axes are ARKit or OpenCV)."""
        return pose_matrix(self.translation, self.quaternion)


@dataclass(frozen=True)
class Odometry:
    rows: list[OdometryRow]
    has_header: bool
    has_timestamps: bool
    columns: tuple[str, ...]


def _split(line: str) -> list[str]:
    return [cell.strip() for cell in line.split(",")]


def _is_header(cells: list[str]) -> bool:
    try:
        float(cells[0])
    except ValueError:
        return True
    return False


def read_odometry(path: Path) -> Odometry:
    """Parse and check every row; errors name the file, the line and what is wrong."""
    if not path.is_file():
        raise InputError(f"{path}: missing (a Stray Scanner capture has odometry.csv)")
    lines = [(n, line) for n, line in enumerate(path.read_text(errors="replace").splitlines(), start=1)
             if line.strip()]
    if not lines:
        raise InputError(f"{path}: empty file, no poses")
    first = _split(lines[0][1])
    has_header = _is_header(first)
    if has_header:
        columns = tuple(c.lower() for c in first)
        missing = [c for c in POSE_COLUMNS if c not in columns]
        if missing:
            raise InputError(f"{path}: header {', '.join(first)!r} lacks column(s) {', '.join(missing)}")
        body = lines[1:]
    else:
        columns = POSE_COLUMNS
        body = lines
    if not body:
        raise InputError(f"{path}: header only, no poses")
    index = {c: i for i, c in enumerate(columns)}
    has_timestamps = "timestamp" in index
    with_intrinsics = all(c in index for c in INTRINSIC_COLUMNS)
    rows: list[OdometryRow] = []
    for number, line in body:
        cells = _split(line)
        if len(cells) != len(columns):
            what = "the header" if has_header else "the header-less layout x, y, z, qx, qy, qz, qw"
            raise InputError(f"{path}: line {number} has {len(cells)} columns, expected {len(columns)} as in {what}")
        where = f"{path}: line {number}"
        try:
            values = {c: float(cells[index[c]]) for c in POSE_COLUMNS}
            intr = tuple(float(cells[index[c]]) for c in INTRINSIC_COLUMNS) if with_intrinsics else None
            stamp = seconds_to_ns(cells[index["timestamp"]], where) if has_timestamps else None
        except ValueError as exc:
            raise InputError(f"{where}: not a number ({exc})") from None
        q = np.array([values["qx"], values["qy"], values["qz"], values["qw"]])
        norm = float(np.linalg.norm(q))
        if not np.isfinite(norm) or abs(norm - 1.0) > 0.01:
            raise InputError(f"{where}: quaternion (qx, qy, qz, qw) has norm {norm:.4f}, expected 1")
        t = np.array([values["x"], values["y"], values["z"]])
        if not np.all(np.isfinite(t)):
            raise InputError(f"{where}: translation is not finite")
        frame = cells[index["frame"]] if "frame" in index else f"{len(rows):06d}"
        rows.append(OdometryRow(stamp, frame, t, q / norm, intr))
    if has_timestamps:
        stamps = np.array([r.timestamp_ns for r in rows], dtype=np.int64)
        bad = np.flatnonzero(np.diff(stamps) <= 0)
        if len(bad):
            raise InputError(f"{path}: timestamps not strictly increasing at data row {int(bad[0]) + 2}")
    return Odometry(rows, has_header, has_timestamps, columns)
