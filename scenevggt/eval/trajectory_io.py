"""Trajectories from files: TUM text (`t tx ty tz qx qy qz qw`) and our MCAPs (pose channels)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from data_schemas import topics as T
from data_schemas.atomic import AtomicOutput
from data_schemas.messages import decode_pose
from data_schemas.reader import McapFile
from scenevggt.errors import InputError

from .trajectory import Trajectory

POSE_CHANNELS = {"raw": T.POSE_RAW, "smoothed": T.POSE_SMOOTHED, "gt": T.GT_POSE}


def read_tum(path: str | os.PathLike) -> Trajectory:
    """Comment lines start with '#'; values separated by spaces or commas (as TUM / evo accept)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read TUM trajectory ({exc})") from None
    rows = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 8:
            raise InputError(f"{path}:{number}: expected 8 values 't tx ty tz qx qy qz qw', got {len(parts)}")
        try:
            values = [float(v) for v in parts]
        except ValueError:
            raise InputError(f"{path}:{number}: not a number in {line!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"{path}:{number}: NaN or infinite value in {line!r}")
        if math.hypot(*values[4:8]) < 1e-9:
            raise InputError(f"{path}:{number}: quaternion qx qy qz qw is zero, not a rotation")
        rows.append(values)
    if not rows:
        raise InputError(f"{path}: no poses in TUM trajectory file")
    a = np.array(rows, dtype=np.float64)
    return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:8], name=path.name)


def write_tum(path: str | os.PathLike, trajectory: Trajectory, *, force: bool = False) -> None:
    out = AtomicOutput(path, force=force)
    try:
        with open(out.tmp_path, "w") as f:
            f.write("# timestamp tx ty tz qx qy qz qw\n")
            for t, p, q in zip(trajectory.timestamps, trajectory.positions, trajectory.quats_xyzw):
                f.write(f"{t:.9f} {p[0]:.9f} {p[1]:.9f} {p[2]:.9f} {q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}\n")
        out.commit()
    except BaseException:
        out.discard()
        raise


def read_mcap_trajectory(path: str | os.PathLike, topic: str) -> Trajectory:
    """Poses of one PoseInFrame channel; stamps from the messages' log time (= data time)."""
    file = McapFile(path)
    if topic not in file.topics():
        have = ", ".join(sorted(file.topics())) or "no channels"
        raise InputError(f"{file.path}: no pose channel {topic} (the file has: {have})")
    stamps, poses = [], []
    for msg in file.messages([topic]):
        pose = decode_pose(msg.message)
        if not np.all(np.isfinite(pose)):
            raise InputError(f"{file.path}: {topic} at t={msg.log_time_ns} ns: pose has NaN or infinite values")
        stamps.append(msg.log_time_ns)
        poses.append(pose)
    if not poses:
        raise InputError(f"{file.path}: pose channel {topic} has no messages")
    return Trajectory.from_matrices(np.array(stamps, dtype=np.float64) / 1e9, np.array(poses), name=file.path.name)


def load_trajectory(path: str | os.PathLike, which: str = "raw") -> Trajectory:
    """`.txt`/`.tum` -> TUM text; an MCAP -> its `which` pose channel (raw / smoothed / gt)."""
    p = Path(path)
    if p.suffix.lower() in (".txt", ".tum", ".csv"):
        return read_tum(p)
    if which not in POSE_CHANNELS:
        raise InputError(f"pose channel must be one of {', '.join(POSE_CHANNELS)}, got {which!r}")
    return read_mcap_trajectory(p, POSE_CHANNELS[which])
