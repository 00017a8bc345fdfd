"""The geometry backend interface: one list of frames in, depth / confidence / cameras / tracks out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.pipeline.block import TrackResult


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


class GeometryBackend(Protocol):
    name: str

    def predict(self, frames: list[Frame]) -> ListPrediction:
        """Geometry of one list (previous keyframes first, then the block)."""
