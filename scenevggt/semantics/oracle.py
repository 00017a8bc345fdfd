"""BlockGeometry from ground truth (GT poses + recorded depth) with reprojection tracks.

Why: the semantic stage is tested and benchmarked on its own, with geometry that is exactly right, so a
failure points at semantics and not at odometry. The tracker follows each query point by unprojecting it
with frame 0's depth and projecting it into every list frame; a point hidden behind something nearer
(depth test) or outside the image gets confidence 0, as a real tracker's lost point would.
"""

from __future__ import annotations

import cv2
import numpy as np

from data_schemas.records import Frame
from scenevggt.block_types import BlockGeometry, TrackResult


def depth_at_colour(frame: Frame) -> np.ndarray:
    """The frame's depth resampled to the colour resolution (nearest; NaN and 0 stay invalid); all NaN for a
    colour frame without depth (a realistic sensor drops some)."""
    h, w = frame.rgb.shape[:2]
    if frame.depth is None:
        return np.full((h, w), np.nan, np.float32)
    d = frame.depth.astype(np.float32)
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan).astype(np.float32)
    if d.shape != (h, w):
        d = cv2.resize(d, (w, h), interpolation=cv2.INTER_NEAREST)
    return d


def reprojection_tracker(depth: np.ndarray, poses: np.ndarray, intrinsics, occlusion_tol_m: float = 0.03):
    """A `track(query_points)` callable over a list with known depth [S,H,W] and poses [S,4,4]."""

    def track(query: np.ndarray) -> TrackResult:
        q = np.asarray(query, dtype=np.float64).reshape(-1, 2)
        S, H, W = depth.shape
        K0 = intrinsics[0]
        x, y = np.round(q[:, 0]).astype(int).clip(0, W - 1), np.round(q[:, 1]).astype(int).clip(0, H - 1)
        z = depth[0][y, x].astype(np.float64)
        ok0 = np.isfinite(z)
        z = np.where(ok0, z, 1.0)
        cam = np.stack([(q[:, 0] - K0.cx) / K0.fx * z, (q[:, 1] - K0.cy) / K0.fy * z, z], axis=1)
        world = cam @ poses[0][:3, :3].T + poses[0][:3, 3]
        points = np.zeros((S, len(q), 2), np.float32)
        conf = np.zeros((S, len(q)), np.float32)
        for s in range(S):
            K = intrinsics[s]
            Tcw = np.linalg.inv(poses[s])
            c = world @ Tcw[:3, :3].T + Tcw[:3, 3]
            zc = np.where(c[:, 2] > 1e-6, c[:, 2], 1e-6)
            u, v = K.fx * c[:, 0] / zc + K.cx, K.fy * c[:, 1] / zc + K.cy
            points[s] = np.stack([u, v], axis=1)
            ui, vi = np.round(u).astype(int), np.round(v).astype(int)
            inside = ok0 & (c[:, 2] > 1e-6) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
            zo = np.full(len(q), np.nan)
            zo[inside] = depth[s][vi[inside], ui[inside]]
            with np.errstate(invalid="ignore"):
                seen = inside & (np.abs(zo - c[:, 2]) <= occlusion_tol_m)
            conf[s] = seen.astype(np.float32)
        return TrackResult(points, conf.copy(), conf)

    return track


def oracle_block(block_index: int, frames: list[Frame], num_keyframes: int) -> BlockGeometry:
    depth = np.stack([depth_at_colour(f) for f in frames])
    poses = np.stack([np.asarray(f.gt_T_world_camera, dtype=np.float64) for f in frames])
    intr = [f.intrinsics for f in frames]
    conf = np.where(np.isfinite(depth), 1.0, 0.0).astype(np.float32)
    return BlockGeometry(block_index, list(frames), num_keyframes, poses, poses.copy(), depth, conf, intr,
                         reprojection_tracker(depth, poses, intr))

