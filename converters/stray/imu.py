"""Stray Scanner `imu.csv` (`timestamp, a_x, a_y, a_z, alpha_x, alpha_y, alpha_z`).

The accelerometer unit changed twice although the header never did (app git history):
- Aug 2021 - Feb 2022: CMDeviceMotion userAcceleration + gravity, in g;
- Feb 2022 - Feb 2025: the same times 9.81, in m/s^2;
- since Feb 2025: raw CMAccelerometerData, in g (the docs still say m/s^2).
So the unit is read from the data: the median |a| is about 1 for g and about 9.8 for m/s^2.
Axes and sign are CoreMotion's (device frame; at rest the reading points away from the ground with the
opposite sign of a ROS IMU): they are stored as the device reports them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from converters.phone_common import STANDARD_GRAVITY, seconds_to_ns
from data_schemas.records import ImuSample
from data_schemas.errors import InputError

IMU_COLUMNS = ("timestamp", "a_x", "a_y", "a_z", "alpha_x", "alpha_y", "alpha_z")
UNITS = ("auto", "g", "m/s2")


@dataclass(frozen=True)
class ImuData:
    samples: list[ImuSample]  # m/s^2 and rad/s
    source_unit: str  # "g" or "m/s2"
    detected: bool  # True when the unit came from |a|, False when the user said it
    median_norm: float  # in the source unit


def detect_unit(accel: np.ndarray, path: Path) -> str:
    norm = float(np.median(np.linalg.norm(accel, axis=1)))
    if 0.5 <= norm <= 2.0:
        return "g"
    if 5.0 <= norm <= 20.0:
        return "m/s2"
    raise InputError(f"{path}: cannot tell the accelerometer unit: median |a| = {norm:.3g} is neither about 1 (g) "
                     f"nor about 9.8 (m/s^2); pass --imu-unit g or --imu-unit m/s2")


def read_imu(path: Path, unit: str = "auto") -> ImuData:
    if unit not in UNITS:
        raise InputError(f"unknown IMU unit {unit!r} (choose from {', '.join(UNITS)})")
    lines = [(n, line) for n, line in enumerate(path.read_text(errors="replace").splitlines(), start=1)
             if line.strip()]
    if lines:
        try:
            float(lines[0][1].split(",")[0])
        except ValueError:
            header = tuple(c.strip().lower() for c in lines[0][1].split(","))
            if header[:len(IMU_COLUMNS)] != IMU_COLUMNS:
                raise InputError(f"{path}: header {lines[0][1]!r} is not {', '.join(IMU_COLUMNS)!r}") from None
            lines = lines[1:]
    stamps: list[int] = []
    values: list[list[float]] = []
    for number, line in lines:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(IMU_COLUMNS):
            raise InputError(f"{path}: line {number} has {len(cells)} columns, expected {len(IMU_COLUMNS)} "
                             f"({', '.join(IMU_COLUMNS)})")
        try:
            stamps.append(seconds_to_ns(cells[0], f"{path}: line {number}"))
            values.append([float(c) for c in cells[1:]])
        except ValueError as exc:
            raise InputError(f"{path}: line {number}: not a number ({exc})") from None
    if not stamps:
        return ImuData([], "none", False, float("nan"))
    data = np.array(values, dtype=np.float64)
    source_unit = detect_unit(data[:, :3], path) if unit == "auto" else unit
    scale = STANDARD_GRAVITY if source_unit == "g" else 1.0
    samples = [ImuSample(t, tuple(float(v) * scale for v in row[:3]), tuple(float(v) for v in row[3:]))
               for t, row in zip(stamps, data)]
    return ImuData(samples, source_unit, unit == "auto", float(np.median(np.linalg.norm(data[:, :3], axis=1))))
