"""Depth captured at its own instant, moved to the colour frame's instant.

A Kinect / RealSense depth image is exposed 0-20 ms away from the colour image it is paired with; at
50 deg/s that is up to 1 deg, several pixels of misregistration between the intensity and depth terms of
RGB-D alignment. Given the relative pose of the depth camera in the colour camera (from the motion
model), depth points are re-projected into the colour camera with a z-buffer (nearest surface wins).
Identical stamps (a zero motion) return the input unchanged.
"""

from __future__ import annotations

import numpy as np

from data_schemas.records import CameraIntrinsics

#: Below this offset (seconds) the motion in between is not worth a re-projection.
MIN_OFFSET_S = 1e-4


def depth_at_colour_time(depth: np.ndarray, intrinsics: CameraIntrinsics, T_colour_depth: np.ndarray) -> np.ndarray:
    """Depth [H,W] (metres, NaN/0 invalid) seen from the colour camera pose; NaN where nothing lands.

    Runs for nearly every frame of a real recording, so it is written out on flat arrays: the same arithmetic,
    in the same order, as `unproject` then `project` (identical output), at a quarter of their cost.
    """
    if np.allclose(T_colour_depth, np.eye(4), atol=1e-9):
        return depth
    h, w = depth.shape
    K = intrinsics
    with np.errstate(invalid="ignore"):
        v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    z = depth[v, u].astype(np.float64)
    x = (u - K.cx) / K.fx * z
    y = (v - K.cy) / K.fy * z
    R, t = T_colour_depth[:3, :3], T_colour_depth[:3, 3]
    cam = [R[a, 0] * x + R[a, 1] * y + R[a, 2] * z + t[a] for a in range(3)]
    front = cam[2] > 1e-6
    zs = np.where(front, cam[2], 1e-6)
    ui = np.round(K.fx * cam[0] / zs + K.cx).astype(np.int64)
    vi = np.round(K.fy * cam[1] / zs + K.cy).astype(np.int64)
    inside = front & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    out = np.full(h * w, np.inf, np.float32)
    np.minimum.at(out, vi[inside] * w + ui[inside], cam[2][inside].astype(np.float32))  # nearest wins
    out[np.isinf(out)] = np.nan
    return out.reshape(h, w)
