"""Depth maps to world points (raw poses, as the paper says), keeping only confident pixels."""

from __future__ import annotations

import numpy as np

from data_schemas import camera
from data_schemas.records import CameraIntrinsics


def unproject(depth: np.ndarray, rgb: np.ndarray, intrinsics: CameraIntrinsics, T_world_camera: np.ndarray,
              mask: np.ndarray, stride: int = 1, max_depth: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """World points float32 [M,3] and colours uint8 [M,3] of the masked pixels (every stride-th pixel)."""
    u, v, z = camera.depth_pixels(depth, stride=stride, max_depth=max_depth, mask=mask)
    world = camera.unproject(u, v, z, intrinsics, T_world_camera)
    return world.astype(np.float32), rgb[v, u].astype(np.uint8)
