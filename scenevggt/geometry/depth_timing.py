"""Depth captured at its own instant, moved to the colour frame's instant.

A Kinect / RealSense depth image is exposed 0-20 ms away from the colour image it is paired with; at
50 deg/s that is up to 1 deg, several pixels of misregistration between the intensity and depth terms of
RGB-D alignment. Given the relative pose of the depth camera in the colour camera (from the motion
model), depth points are re-projected into the colour camera with a z-buffer (nearest surface wins).
Identical stamps (a zero motion) return the input unchanged.
"""

from __future__ import annotations

import numpy as np

from data_schemas.camera import reproject_depth
from data_schemas.records import CameraIntrinsics

#: Below this offset (seconds) the motion in between is not worth a re-projection.
MIN_OFFSET_S = 1e-4


def depth_at_colour_time(depth: np.ndarray, intrinsics: CameraIntrinsics, T_colour_depth: np.ndarray) -> np.ndarray:
    """Depth [H,W] (metres, NaN/0 invalid) seen from the colour camera pose; NaN where nothing lands."""
    if np.allclose(T_colour_depth, np.eye(4), atol=1e-9):
        return depth
    return reproject_depth(depth, intrinsics, T_colour_depth)
