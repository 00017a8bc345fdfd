"""Everything diff compares, read once from an output MCAP (diagnostics and other non-deterministic
channels are skipped)."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from data_schemas import topics as T
from data_schemas.messages import decode_instance_image, decode_point_cloud, decode_pose
from data_schemas.reader import McapFile
from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer
from data_schemas.timeline import OUTPUT_TOPICS, ObjectTimeline

POSE_TOPICS = (T.POSE_RAW, T.POSE_SMOOTHED, T.POSE_FINAL)
# channels compared through their meaning (poses, objects, ...), or derived from another compared one
SEMANTIC_TOPICS = {T.POSE_RAW, T.POSE_SMOOTHED, T.POSE_FINAL, T.TF, T.MAP_POINTS, T.OBJECT_STATES, T.OBJECTS_SCENE,
                   T.CHANGE_EVENTS, T.SEATS, T.OUT_INSTANCE_IMAGE,
                   # the viewer channels are derived from the poses and the map points
                   T.TF_STATIC, T.TF_GROUNDTRUTH, T.TRAJECTORY_RAW, T.TRAJECTORY_SMOOTHED, T.TRAJECTORY_GT,
                   T.TRAJECTORY_FINAL, T.POSE_ERROR, T.MAP_ACCUMULATED}


@dataclass
class Poses:
    times_ns: np.ndarray  # int64 [N]
    matrices: np.ndarray  # float64 [N, 4, 4]


@dataclass
class RunData:
    path: Path
    schemas: dict[str, str]  # topic -> schema name (deterministic channels)
    ignored: list[str]  # non-deterministic channels skipped
    poses: dict[str, Poses]
    objects: list[tuple[int, list[ObjectState]]]  # per block
    events: list[ChangeEvent]
    seats: list[tuple[int, list[SeatAnswer]]]
    cloud_counts: list[tuple[int, int]]  # per block (time, points)
    cloud_points: np.ndarray | None  # all map points, only when asked (Chamfer)
    instance_digests: dict[int, str]  # per frame time; pixels are re-read only where they differ
    raw_digests: dict[str, list[tuple[int, str]]]  # other channels: (log time, sha256 of the payload)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)


def _deterministic(channel) -> bool:
    spec = T.TOPICS.get(channel.topic)
    if spec is not None and not spec.deterministic:
        return False
    return channel.metadata.get("deterministic", "true") != "false"


def load_run(path: str | os.PathLike, *, with_points: bool = False) -> RunData:
    file = McapFile(path)
    schemas, ignored = {}, []
    for ch in file.channels():
        if _deterministic(ch):
            schemas[ch.topic] = ch.schema_name
        else:
            ignored.append(ch.topic)
    pose_lists: dict[str, tuple[list, list]] = {t: ([], []) for t in POSE_TOPICS if t in schemas}
    timeline = ObjectTimeline()
    counts, points, instances = [], [], {}
    raw: dict[str, list[tuple[int, str]]] = {}
    for msg in file.messages(sorted(schemas)):
        t = msg.log_time_ns
        if msg.topic in pose_lists:
            pose_lists[msg.topic][0].append(t)
            pose_lists[msg.topic][1].append(decode_pose(msg.message))
        elif timeline.take(msg, OUTPUT_TOPICS):
            pass
        elif msg.topic == T.MAP_POINTS:
            xyz, _ = decode_point_cloud(msg.message)
            counts.append((t, len(xyz)))
            if with_points:
                points.append(xyz)
        elif msg.topic == T.OUT_INSTANCE_IMAGE:
            instances[t] = hashlib.sha256(msg.raw).hexdigest()
        elif msg.topic not in SEMANTIC_TOPICS:
            raw.setdefault(msg.topic, []).append((t, hashlib.sha256(msg.raw).hexdigest()))
    poses = {topic: Poses(np.array(ts, dtype=np.int64), np.array(ms, dtype=np.float64).reshape(-1, 4, 4))
             for topic, (ts, ms) in pose_lists.items()}
    cloud = np.concatenate(points) if with_points and points else (np.zeros((0, 3), np.float32) if with_points else None)
    return RunData(file.path, schemas, ignored, poses, timeline.objects, timeline.events, timeline.seats, counts,
                   cloud, instances, raw,
                   file.metadata())


def instance_image_at(path: Path, t_ns: int) -> np.ndarray | None:
    for msg in McapFile(path).messages([T.OUT_INSTANCE_IMAGE], start_ns=t_ns, end_ns=t_ns):
        return decode_instance_image(msg.message)
    return None
