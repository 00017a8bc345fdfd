"""What the geometry stage hands to the semantic stage for one list (previous keyframes + block)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from data_schemas.records import CameraIntrinsics, Frame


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
