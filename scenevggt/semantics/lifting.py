"""2D instance -> 3D points: depth, pose and mask, valid depth and confidence only (paper, 3D segmentation)."""

from __future__ import annotations

import numpy as np

from data_schemas.records import CameraIntrinsics


def lift_mask(mask: np.ndarray, depth: np.ndarray, depth_conf: np.ndarray | None, intrinsics: CameraIntrinsics,
              T_world_camera: np.ndarray, min_conf: float, max_points: int,
              bbox: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """World points float32 [P, 3] of the mask's pixels with finite positive depth and conf >= min_conf.

    Evenly thinned to `max_points` (deterministic) so that a large mask does not dominate the cost.
    `bbox` (y0, y1, x0, x1), when known, restricts the work to the mask's crop.
    """
    y0, y1, x0, x1 = bbox if bbox is not None else (0, mask.shape[0], 0, mask.shape[1])
    d = depth[y0:y1, x0:x1]
    with np.errstate(invalid="ignore"):
        valid = mask[y0:y1, x0:x1] & np.isfinite(d) & (d > 0)
    if depth_conf is not None:
        valid &= depth_conf[y0:y1, x0:x1] >= min_conf
    v, u = np.nonzero(valid)
    v, u = v + y0, u + x0
    if len(u) > max_points > 0:
        pick = np.linspace(0, len(u) - 1, max_points).astype(np.int64)
        u, v = u[pick], v[pick]
    z = depth[v, u].astype(np.float64)
    x = (u - intrinsics.cx) / intrinsics.fx * z
    y = (v - intrinsics.cy) / intrinsics.fy * z
    cam = np.stack([x, y, z], axis=1)
    world = cam @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
    return world.astype(np.float32)
