"""Everything a report shows, read once from a replay output (and, when given, its input with ground truth).

The only I/O of the report: the figures and the page are built from `ReportData` alone.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from data_schemas import topics as T
from data_schemas.messages import decode_point_cloud, decode_pose
from data_schemas.reader import McapFile
from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer
from data_schemas.timeline import OUTPUT_TOPICS, ObjectTimeline
from data_schemas.transforms import relative_rotation_angles_deg
from scenevggt.errors import InputError

DEPTH_MATCH_NS = 20_000_000  # a colour frame "has depth" when a depth image lies within 20 ms of it


@dataclass
class GroundTruthComparison:
    """The estimate after the alignment `eval` uses, paired with the ground truth."""

    times_s: np.ndarray  # [P] pair times (estimate clock)
    gt_positions: np.ndarray  # [P, 3]
    est_positions: np.ndarray  # [P, 3] aligned
    trans_err_m: np.ndarray  # [P]
    rot_err_deg: np.ndarray  # [P]
    metrics: dict[str, Any]  # eval's JSON report
    alignment_matrix: np.ndarray  # 4x4 similarity applied to the estimate and its map


@dataclass
class ReportData:
    path: Path
    gt_path: Path | None
    replay: dict[str, str]  # the output's provenance metadata
    start_ns: int
    pose_times_s: np.ndarray  # [N] seconds since start_ns
    positions: np.ndarray  # [N, 3] raw estimate, unaligned
    map_points: np.ndarray  # [M, 3] float32, unaligned
    map_colors: np.ndarray | None  # [M, 3] uint8
    objects: list[tuple[int, list[ObjectState]]]
    events: list[ChangeEvent]
    seats: list[tuple[int, list[SeatAnswer]]]
    diagnostics: list[dict[str, Any]]  # per block
    gt: GroundTruthComparison | None = None
    frames_without_depth_s: list[float] = field(default_factory=list)  # colour frame times, from the input
    note_no_gt: str = ""  # why the ground-truth panels are missing

    @property
    def config(self) -> dict[str, Any]:
        try:
            return json.loads(self.replay.get("config", "{}"))
        except json.JSONDecodeError:
            return {}


def _compare_with_ground_truth(path: Path, gt_path: Path, start_ns: int, options) -> GroundTruthComparison:
    from scenevggt.eval.evaluate import evaluate

    metrics, ate, _ = evaluate(path, gt_path, options)
    rot = relative_rotation_angles_deg(ate.reference.rotations(), ate.estimate.rotations())
    return GroundTruthComparison(ate.estimate.timestamps - start_ns / 1e9, ate.reference.positions,
                                 ate.estimate.positions, np.asarray(ate.errors), rot, metrics,
                                 ate.alignment.matrix())


def _frames_without_depth(gt_path: Path, start_ns: int) -> list[float]:
    scan = McapFile(gt_path).scan(keep_stamps=[T.COLOR_IMAGE, T.DEPTH_IMAGE])
    colour = np.array(sorted(scan.stamps.get(T.COLOR_IMAGE, [])), dtype=np.int64)
    depth = np.array(sorted(scan.stamps.get(T.DEPTH_IMAGE, [])), dtype=np.int64)
    if not len(colour):
        return []
    if not len(depth):
        return [(t - start_ns) / 1e9 for t in colour]
    k = np.searchsorted(depth, colour)
    before, after = depth[np.clip(k - 1, 0, len(depth) - 1)], depth[np.clip(k, 0, len(depth) - 1)]
    nearest = np.minimum(np.abs(before - colour), np.abs(after - colour))
    return [(t - start_ns) / 1e9 for t in colour[nearest > DEPTH_MATCH_NS]]


def load_report_data(path: str | os.PathLike, gt_path: str | os.PathLike | None = None,
                     eval_options: Any = None) -> ReportData:
    """Read a replay output (and its input, for ground truth, compared as `eval` with `eval_options`, default
    its defaults). A missing pose channel is a clear error."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    file = McapFile(path)
    topics = file.topics()
    if T.POSE_RAW not in topics:
        raise InputError(f"{path}: no estimated poses (channel {T.POSE_RAW}); is this a replay output?")
    replay = file.metadata().get(T.REPLAY_METADATA, {})
    times, poses, points, colors, diags = [], [], [], [], []
    timeline = ObjectTimeline()
    wanted = [T.POSE_RAW, T.MAP_POINTS, T.OBJECT_STATES, T.CHANGE_EVENTS, T.SEATS, T.DIAGNOSTICS]
    for msg in file.messages([t for t in wanted if t in topics]):
        if msg.topic == T.POSE_RAW:
            times.append(msg.log_time_ns)
            poses.append(decode_pose(msg.message)[:3, 3])
        elif msg.topic == T.MAP_POINTS:
            xyz, rgb = decode_point_cloud(msg.message)
            points.append(np.asarray(xyz, np.float32))
            colors.append(None if rgb is None else np.asarray(rgb, np.uint8))
        elif timeline.take(msg, OUTPUT_TOPICS):
            pass
        else:
            diags.append(dict(msg.message))
    start = int(replay.get("first_frame_ns") or (times[0] if times else 0))
    cloud = np.concatenate(points) if points else np.zeros((0, 3), np.float32)
    cloud_rgb = np.concatenate(colors) if colors and all(c is not None for c in colors) else None
    data = ReportData(path, None if gt_path is None else Path(gt_path), replay, start,
                      (np.array(times, np.int64) - start) / 1e9, np.array(poses, np.float64).reshape(-1, 3),
                      cloud, cloud_rgb, timeline.objects, timeline.events, timeline.seats, diags)
    if gt_path is None:
        data.note_no_gt = "no ground truth given (--gt IN.mcap): trajectory error and metrics are left out"
        return data
    gt_path = Path(gt_path)
    if not gt_path.is_file():
        raise InputError(f"{gt_path}: no such file")
    if gt_path.suffix.lower() in (".txt", ".tum"):  # a TUM trajectory: poses only
        data.gt = _compare_with_ground_truth(path, gt_path, start, eval_options)
        return data
    if T.GT_POSE not in McapFile(gt_path).topics():
        data.note_no_gt = f"{gt_path.name} has no ground-truth poses ({T.GT_POSE}): trajectory error is left out"
    else:
        data.gt = _compare_with_ground_truth(path, gt_path, start, eval_options)
    data.frames_without_depth_s = _frames_without_depth(gt_path, start)
    return data
