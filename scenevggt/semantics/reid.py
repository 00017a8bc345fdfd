"""Re-identification of a new tracklet with a remembered object (paper, 3D segmentation).

Two tests, each class-consistent: the 3D IoU of the axis-aligned boxes of the point clouds, and the
Chamfer distance between per-frame median points (the new tracklet's, up to one per frame, against the
object's stored history) under a threshold (0.3 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d


def box_iou(a_min: np.ndarray, a_max: np.ndarray, b_min: np.ndarray, b_max: np.ndarray) -> float:
    """Intersection over union of two axis-aligned 3D boxes (0 for degenerate ones)."""
    inter = np.clip(np.minimum(a_max, b_max) - np.maximum(a_min, b_min), 0, None)
    vi = float(np.prod(inter))
    va = float(np.prod(np.clip(np.asarray(a_max) - a_min, 0, None)))
    vb = float(np.prod(np.clip(np.asarray(b_max) - b_min, 0, None)))
    union = va + vb - vi
    return vi / union if union > 0 else 0.0


def _cloud(points: np.ndarray) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64).reshape(-1, 3)))


def chamfer_distance(a: np.ndarray, b: np.ndarray, mode: str = "mean") -> float:
    """Symmetric Chamfer distance: "mean" averages the two directed mean nearest-neighbour distances (the
    paper's Chamfer); "min" takes the smaller one (the authors' code). inf when either set is empty."""
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    ca, cb = _cloud(a), _cloud(b)
    ab = float(np.mean(np.asarray(ca.compute_point_cloud_distance(cb))))
    ba = float(np.mean(np.asarray(cb.compute_point_cloud_distance(ca))))
    return min(ab, ba) if mode == "min" else 0.5 * (ab + ba)


@dataclass
class ReidCandidate:
    """What a new tracklet brings to re-identification."""

    class_name: str
    medians: np.ndarray  # [F, 3] per-frame median (or mean) points
    box_min: np.ndarray
    box_max: np.ndarray


@dataclass
class ReidTarget:
    object_id: int
    class_name: str
    medians: np.ndarray
    box_min: np.ndarray
    box_max: np.ndarray


@dataclass
class ReidParams:
    iou_threshold: float = 0.3
    use_iou: bool = True
    chamfer_threshold_m: float = 0.3
    chamfer_mode: str = "mean"


def match_score(c: ReidCandidate, t: ReidTarget, params: ReidParams) -> tuple[bool, float, float]:
    """(matches, chamfer distance, box IoU); different classes never match."""
    if c.class_name != t.class_name:
        return False, float("inf"), 0.0
    d = chamfer_distance(c.medians, t.medians, params.chamfer_mode)
    iou = box_iou(c.box_min, c.box_max, t.box_min, t.box_max) if params.use_iou else 0.0
    ok = d <= params.chamfer_threshold_m or (params.use_iou and iou >= params.iou_threshold)
    return ok, d, iou


def assign_reid(candidates: list[ReidCandidate], targets: list[ReidTarget], params: ReidParams) -> list[int | None]:
    """One-to-one matching, best pairs first (smallest Chamfer distance, then largest IoU, then lowest ids)."""
    pairs = []
    for i, c in enumerate(candidates):
        for t in targets:
            ok, d, iou = match_score(c, t, params)
            if ok:
                pairs.append((d, -iou, i, t.object_id))
    pairs.sort()
    result: list[int | None] = [None] * len(candidates)
    taken: set[int] = set()
    for _, _, i, oid in pairs:
        if result[i] is None and oid not in taken:
            result[i] = oid
            taken.add(oid)
    return result
