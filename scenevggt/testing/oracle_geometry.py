"""BlockGeometry from ground truth (GT poses + recorded depth) with reprojection tracks.

Why: the semantic stage is tested and benchmarked on its own, with geometry that is exactly right, so a
failure points at semantics and not at odometry. The tracker follows each query point by unprojecting it
with frame 0's depth and projecting it into every list frame; a point hidden behind something nearer
(depth test) or outside the image gets confidence 0, as a real tracker's lost point would.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from data_schemas import camera
from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.block_types import BlockGeometry, TrackResult
from scenevggt.geometry.sensor_depth import depth_at_colour


def reprojection_tracker(depth: np.ndarray, poses: np.ndarray, intrinsics: Sequence[CameraIntrinsics],
                         occlusion_tol_m: float = 0.03) -> Callable[[np.ndarray], TrackResult]:
    """A `track(query_points)` callable over a list with known depth [S,H,W] and poses [S,4,4]."""

    def track(query: np.ndarray) -> TrackResult:
        q = np.asarray(query, dtype=np.float64).reshape(-1, 2)
        S, H, W = depth.shape
        K0 = intrinsics[0]
        x, y = np.round(q[:, 0]).astype(int).clip(0, W - 1), np.round(q[:, 1]).astype(int).clip(0, H - 1)
        z = depth[0][y, x].astype(np.float64)
        ok0 = np.isfinite(z)
        z = np.where(ok0, z, 1.0)
        world = camera.unproject(q[:, 0], q[:, 1], z, K0, poses[0])
        points = np.zeros((S, len(q), 2), np.float32)
        conf = np.zeros((S, len(q)), np.float32)
        for s in range(S):
            # the point must be the surface seen there (two-sided): a nearer occluder or a hole loses it
            p = camera.project(world, intrinsics[s], poses[s], depth[s], camera.DepthTest.ON_SURFACE,
                               camera.DepthTolerance(occlusion_tol_m), camera.InvalidDepth.HIDDEN)
            points[s] = np.stack([p.u, p.v], axis=1)
            conf[s] = (ok0 & p.visible).astype(np.float32)
        return TrackResult(points, conf.copy(), conf)

    return track


def oracle_block(block_index: int, frames: list[Frame], num_keyframes: int) -> BlockGeometry:
    depth = np.stack([depth_at_colour(f) for f in frames])
    poses = np.stack([np.asarray(f.gt_T_world_camera, dtype=np.float64) for f in frames])
    intr = [f.intrinsics for f in frames]
    conf = np.where(np.isfinite(depth), 1.0, 0.0).astype(np.float32)
    return BlockGeometry(block_index, list(frames), num_keyframes, poses, poses.copy(), depth, conf, intr,
                         reprojection_tracker(depth, poses, intr))

