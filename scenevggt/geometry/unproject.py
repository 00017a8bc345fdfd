"""Depth maps to world points (raw poses, as the paper says), keeping only confident pixels."""

from __future__ import annotations

import numpy as np

from data_schemas.records import CameraIntrinsics


def unproject(depth: np.ndarray, rgb: np.ndarray, intrinsics: CameraIntrinsics, T_world_camera: np.ndarray,
              mask: np.ndarray, stride: int = 1, max_depth: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """World points float32 [M,3] and colours uint8 [M,3] of the masked pixels (every stride-th pixel)."""
    d = depth[::stride, ::stride]
    keep = mask[::stride, ::stride] & np.isfinite(d) & (d > 0) & (d <= max_depth)
    v, u = np.nonzero(keep)
    z = d[v, u].astype(np.float64)
    u = u * stride
    v = v * stride
    x = (u - intrinsics.cx) / intrinsics.fx * z
    y = (v - intrinsics.cy) / intrinsics.fy * z
    R, t = T_world_camera[:3, :3], T_world_camera[:3, 3]
    # Broadcast arithmetic, not a BLAS matmul: BLAS thread pools oversubscribe a busy 2-core machine.
    world = np.empty((len(z), 3), np.float32)
    for axis in range(3):
        world[:, axis] = R[axis, 0] * x + R[axis, 1] * y + R[axis, 2] * z + t[axis]
    return world, rgb[v, u].astype(np.uint8)
