"""2D instance -> 3D points: depth, pose and mask, valid depth and confidence only (paper, 3D segmentation).

A mask's edge often lies on the background (a segmenter's boundary, depth lagging the colour during a
turn): those pixels carry the depth of whatever is behind the object. Lifted as they are, a chair's box
reaches the wall. Two cuts keep only the object: pixels at a depth discontinuity are dropped, and of the
rest only the depth layer holding most of the mask is kept (sorted depths split where they jump by more
than the object could span between neighbours).
"""

from __future__ import annotations

import numpy as np

from data_schemas import camera
from data_schemas.records import CameraIntrinsics


def depth_edges(d: np.ndarray, jump_rel: float) -> np.ndarray:
    """Pixels whose depth differs from a 4-neighbour's by more than `jump_rel` x the nearer depth."""
    edge = np.zeros(d.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        for a, b, sl_a, sl_b in ((d[1:], d[:-1], np.s_[1:], np.s_[:-1]), (d[:, 1:], d[:, :-1], np.s_[:, 1:],
                                                                          np.s_[:, :-1])):
            jump = np.abs(a - b) > jump_rel * np.fmin(a, b)
            edge[sl_a] |= jump
            edge[sl_b] |= jump
    return edge


def main_depth_layer(z: np.ndarray, mad_k: float, floor_m: float) -> np.ndarray:
    """Boolean keep-mask of the depths around the mask's depth mode: |z - median| <= max(floor_m,
    mad_k x the robust sigma (1.4826 MAD)). Background under a mask edge is a minority far behind; an
    object that does span depth (a table seen obliquely) has a wide spread and keeps its points."""
    if len(z) < 3:
        return np.ones(len(z), dtype=bool)
    med = float(np.median(z))
    sigma = 1.4826 * float(np.median(np.abs(z - med)))
    return np.abs(z - med) <= max(floor_m, mad_k * sigma)


def lift_mask(mask: np.ndarray, depth: np.ndarray, depth_conf: np.ndarray | None, intrinsics: CameraIntrinsics,
              T_world_camera: np.ndarray, min_conf: float, max_points: int,
              bbox: tuple[int, int, int, int] | None = None, edge_jump_rel: float = 0.1,
              layer_mad_k: float = 3.0, layer_floor_m: float = 0.15) -> np.ndarray:
    """World points float32 [P, 3] of the mask's pixels with finite positive depth and conf >= min_conf,
    off depth discontinuities (`edge_jump_rel`, 0 = keep them) and in the mask's main depth layer
    (`layer_mad_k`, 0 = keep every depth).

    Evenly thinned to `max_points` (deterministic) so that a large mask does not dominate the cost.
    `bbox` (y0, y1, x0, x1), when known, restricts the work to the mask's crop.
    """
    y0, y1, x0, x1 = bbox if bbox is not None else (0, mask.shape[0], 0, mask.shape[1])
    m = mask[y0:y1, x0:x1]
    d = depth[y0:y1, x0:x1]
    valid = m & camera.valid_depth(d)
    if depth_conf is not None:
        valid &= depth_conf[y0:y1, x0:x1] >= min_conf
    if edge_jump_rel > 0 and valid.any():
        # the crop grown by one pixel, so the mask's outer edge sees its neighbours outside it
        gy0, gy1, gx0, gx1 = max(0, y0 - 1), min(depth.shape[0], y1 + 1), max(0, x0 - 1), min(depth.shape[1], x1 + 1)
        edges = depth_edges(depth[gy0:gy1, gx0:gx1].astype(np.float32), edge_jump_rel)
        edges = edges[y0 - gy0:y0 - gy0 + (y1 - y0), x0 - gx0:x0 - gx0 + (x1 - x0)]
        off_edge = valid & ~edges
        if off_edge.sum() >= max(3, valid.sum() // 2):  # a small or thin mask, mostly edge, keeps its pixels
            valid = off_edge
    v, u = np.nonzero(valid)
    if layer_mad_k > 0 and len(u):
        keep = main_depth_layer(d[v, u].astype(np.float64), layer_mad_k, layer_floor_m)
        v, u = v[keep], u[keep]
    v, u = v + y0, u + x0
    if len(u) > max_points > 0:
        pick = np.linspace(0, len(u) - 1, max_points).astype(np.int64)
        u, v = u[pick], v[pick]
    world = camera.unproject(u, v, depth[v, u], intrinsics, T_world_camera)
    return world.astype(np.float32)
