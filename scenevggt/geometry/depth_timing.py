"""Depth captured at its own instant, moved to the colour frame's instant.

A Kinect / RealSense depth image is exposed 0-20 ms away from the colour image it is paired with; at
50 deg/s that is up to 1 deg, several pixels of misregistration between the intensity and depth terms of
RGB-D alignment. Given the relative pose of the depth camera in the colour camera (from the motion
model), depth points are re-projected into the colour camera with a z-buffer (nearest surface wins).
Identical stamps (a zero motion) return the input unchanged.
"""

from __future__ import annotations

import numpy as np

#: Below this offset (seconds) the motion in between is not worth a re-projection.
MIN_OFFSET_S = 1e-4


def depth_at_colour_time(depth: np.ndarray, K: np.ndarray, T_colour_depth: np.ndarray) -> np.ndarray:
    """Depth [H,W] (metres, NaN/0 invalid) seen from the colour camera pose; NaN where nothing lands."""
    if np.allclose(T_colour_depth, np.eye(4), atol=1e-9):
        return depth
    h, w = depth.shape
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    z = depth[v, u].astype(np.float64)
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    P = np.stack([x, y, z], axis=1) @ T_colour_depth[:3, :3].T + T_colour_depth[:3, 3]
    zc = P[:, 2]
    ok = zc > 1e-6
    P, zc = P[ok], zc[ok]
    uc = np.rint(P[:, 0] / zc * K[0, 0] + K[0, 2]).astype(np.int64)
    vc = np.rint(P[:, 1] / zc * K[1, 1] + K[1, 2]).astype(np.int64)
    inside = (uc >= 0) & (uc < w) & (vc >= 0) & (vc < h)
    uc, vc, zc = uc[inside], vc[inside], zc[inside]
    out = np.full(h * w, np.inf, np.float32)
    np.minimum.at(out, vc * w + uc, zc.astype(np.float32))  # z-buffer: the nearest surface wins
    out[np.isinf(out)] = np.nan
    return out.reshape(h, w)
