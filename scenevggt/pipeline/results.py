"""What the pipeline returns per block; replay turns these into MCAP channels."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer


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
