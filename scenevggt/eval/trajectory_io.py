"""Trajectories from files: TUM text (`t tx ty tz qx qy qz qw`) and our MCAPs (pose channels)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from converters.tum.lists import read_poses, write_poses
from data_schemas import topics as T
from data_schemas.messages import decode_pose
from data_schemas.reader import McapFile
from scenevggt.errors import InputError

from .trajectory import Trajectory

POSE_CHANNELS = {"raw": T.POSE_RAW, "smoothed": T.POSE_SMOOTHED, "final": T.POSE_FINAL, "gt": T.GT_POSE}


def read_tum(path: str | os.PathLike) -> Trajectory:
    """A TUM trajectory file (the converter's reader, `converters.tum.lists`); stamps need not increase, as
    evo reads them."""
    path = Path(path)
    poses = read_poses(path, increasing=False)
    if not len(poses.values):
        raise InputError(f"{path}: no poses in TUM trajectory file")
    return Trajectory(poses.seconds, poses.values[:, :3], poses.values[:, 3:], name=path.name)


def write_tum(path: str | os.PathLike, trajectory: Trajectory, *, force: bool = False) -> None:
    write_poses(Path(path), trajectory.timestamps, trajectory.positions, trajectory.quats_xyzw, force=force)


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
    """`.txt`/`.tum` -> TUM text; an MCAP -> its `which` pose channel (raw / smoothed / final / gt)."""
    p = Path(path)
    if p.suffix.lower() in (".txt", ".tum", ".csv"):
        return read_tum(p)
    if which not in POSE_CHANNELS:
        raise InputError(f"pose channel must be one of {', '.join(POSE_CHANNELS)}, got {which!r}")
    return read_mcap_trajectory(p, POSE_CHANNELS[which])
