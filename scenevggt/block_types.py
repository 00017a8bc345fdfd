"""The data that crosses stages: backend -> geometry stream -> semantic stage -> pipeline -> replay.

One home at the bottom of `scenevggt`, so that `geometry/`, `semantics/` and `pipeline/` all import it
and none of them imports another to reach a type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from data_schemas.records import CameraIntrinsics, ChangeEvent, Frame, ObjectState, SeatAnswer


@dataclass
class TrackResult:
    points: np.ndarray  # float32 [S, N, 2] pixels (colour resolution) in each list frame
    visibility: np.ndarray  # float32 [S, N] in [0, 1]
    confidence: np.ndarray  # float32 [S, N] in [0, 1]


@dataclass
class BlockGeometry:
    """Metric, globally aligned geometry of one list. Index 0..num_keyframes-1 are previous keyframes."""

    block_index: int
    frames: list[Frame]  # the whole list, keyframes first
    num_keyframes: int
    T_world_camera_raw: np.ndarray  # [S, 4, 4]
    T_world_camera_smoothed: np.ndarray  # [S, 4, 4]
    depth: np.ndarray  # float32 [S, H, W] metric, colour resolution, NaN = invalid
    depth_conf: np.ndarray  # float32 [S, H, W], higher = more confident
    intrinsics: list[CameraIntrinsics]  # per list frame, colour resolution
    track: Callable[[np.ndarray], TrackResult]  # query points [N, 2] in frames[0] pixels -> tracks over the list

    @property
    def block_frames(self) -> list[Frame]:
        return self.frames[self.num_keyframes:]


@dataclass
class ListPrediction:
    """A backend's view of one list, in the list's own frame (list frame 0 is the origin).

    E_camera_world: world-to-camera extrinsics [S,4,4] relative to list frame 0 (E_0 = I).
    depth / depth_conf: [S,H,W] at colour resolution; NaN = no depth. metric: depth and translations
    are already in metres (no scale needed). track: query points [N,2] in frame-0 pixels -> tracks.
    continuous: the poses of every list come from one track that outlives the lists (a keyframe keeps the
    pose it had in the previous list), so the stream anchors the list on the keyframe's raw pose; a
    smoothed anchor would add its smoothing residual as drift at every block.
    """

    E_camera_world: np.ndarray
    depth: np.ndarray
    depth_conf: np.ndarray
    intrinsics: list[CameraIntrinsics]
    metric: bool
    track: Callable[[np.ndarray], TrackResult]
    timings: dict[str, float]
    continuous: bool = False


@dataclass
class FramePose:
    frame_index: int
    timestamp_ns: int
    T_world_camera_raw: np.ndarray  # 4x4, used for unprojection
    T_world_camera_smoothed: np.ndarray  # 4x4, CCMA-smoothed, used as alignment anchor
    instance_ids: np.ndarray | None = None  # uint16 at the colour image's resolution, 0 = none


@dataclass
class BlockResult:
    block_index: int
    timestamp_ns: int  # data time of the block's last frame: the log time of per-block outputs
    frames: list[FramePose]
    map_points: np.ndarray  # float32 Nx3, world frame: points this block added to the map
    map_colors: np.ndarray  # uint8 Nx3
    ego_T_world_camera: np.ndarray  # the user: the camera of the block's last frame
    objects: list[ObjectState] = field(default_factory=list)
    events: list[ChangeEvent] = field(default_factory=list)
    seats: list[SeatAnswer] = field(default_factory=list)
    diagnostics: dict[str, Any] = field(default_factory=dict)  # timings / memory (floats), frame lists: not deterministic


@dataclass
class RevisedPoses:
    """Poses a backend gave out, and where its last state has them (a pose graph's later loop closures): per frame
    index, the pose as listed and the pose now, both (n, 4, 4) in the backend's world."""

    frames: np.ndarray  # (n,) int64 frame indices
    listed: np.ndarray
    now: np.ndarray
