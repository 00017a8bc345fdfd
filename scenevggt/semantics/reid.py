"""Re-identification of a new tracklet with a remembered object (paper, 3D segmentation).

Two tests, each class-consistent (classes of one confusable family count as one: class_families.py): the 3D IoU of the axis-aligned boxes of the point clouds, and the
Chamfer distance between per-frame median points (the new tracklet's, up to one per frame, against the
object's stored history) under a threshold (0.3 m), which widens with the pose uncertainty since the object
was last seen (`ReidTarget.slack_m`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from scenevggt.memory.class_families import CONFUSABLE, Families, compatible

ChamferMode = Literal["mean", "min"]


def _volumes(a_min: np.ndarray, a_max: np.ndarray, b_min: np.ndarray, b_max: np.ndarray) -> tuple[float, float, float]:
    """(intersection, volume of a, volume of b) of two axis-aligned boxes; negative extents count as 0."""
    inter = np.clip(np.minimum(a_max, b_max) - np.maximum(a_min, b_min), 0, None)
    va = np.clip(np.asarray(a_max) - a_min, 0, None)
    vb = np.clip(np.asarray(b_max) - b_min, 0, None)
    return float(np.prod(inter)), float(np.prod(va)), float(np.prod(vb))


def box_iou(a_min: np.ndarray, a_max: np.ndarray, b_min: np.ndarray, b_max: np.ndarray) -> float:
    """Intersection over union of two axis-aligned 3D boxes (0 for degenerate ones)."""
    vi, va, vb = _volumes(a_min, a_max, b_min, b_max)
    union = va + vb - vi
    return vi / union if union > 0 else 0.0


def box_containment(a_min: np.ndarray, a_max: np.ndarray, b_min: np.ndarray, b_max: np.ndarray,
                    margin_m: float = 0.0) -> float:
    """Intersection over the smaller box's volume: 1 when one box lies inside the other (both grown by
    `margin_m`, so a fragment at the very edge of a quantile box, such as a chair's leg, still counts).

    Why besides IoU: an object seen only in part (a chair behind the person sitting on it) has a small box
    inside the box of its later, full view; their IoU is small although they are the same object.
    """
    a_min, a_max = np.asarray(a_min) - margin_m, np.asarray(a_max) + margin_m
    b_min, b_max = np.asarray(b_min) - margin_m, np.asarray(b_max) + margin_m
    vi, va, vb = _volumes(a_min, a_max, b_min, b_max)
    smaller = min(va, vb)
    return vi / smaller if smaller > 0 else 0.0


def chamfer_distance(a: np.ndarray, b: np.ndarray, mode: str = "mean") -> float:
    """Symmetric Chamfer distance: "mean" averages the two directed mean nearest-neighbour distances (the
    paper's Chamfer); "min" takes the smaller one (the authors' code). inf when either set is empty."""
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    # median sets are small (one point per frame, bounded history): a dense distance matrix is cheapest
    d = np.linalg.norm(np.asarray(a, np.float64)[:, None, :] - np.asarray(b, np.float64)[None, :, :], axis=2)
    ab, ba = float(d.min(axis=1).mean()), float(d.min(axis=0).mean())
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
    # the memory has evidence it is gone from its place (missed since last seen, or REMOVED): then only
    # the Chamfer test (same place) may bring it back; box overlap would let a big or bled box at another
    # seat swallow it, and its "moved" or "removed" event would never be sent
    missed: bool = False
    # how far the pose uncertainty since it was last seen may have moved it (odometer.py): the Chamfer gate
    # widens by this
    slack_m: float = 0.0


@dataclass
class ReidParams:
    """The re-identification rule; also the config section [semantics.reid]."""

    iou_threshold: float = 0.3  # 3D box IoU above which a new tracklet joins an object (paper; absent in code)
    use_iou: bool = True  # authors' code: False (Chamfer only)
    # ours, besides IoU: intersection over the smaller box. A partly occluded view (a chair behind its
    # sitter) has a small box inside the full view's box; IoU alone misses that. None = IoU only (paper).
    containment_threshold: float | None = 0.6
    containment_margin_m: float = 0.05  # boxes grow by this for the containment test
    chamfer_threshold_m: float = 0.3  # paper and authors
    chamfer_mode: ChamferMode = "mean"  # "mean" (paper: Chamfer) or "min" (authors: min of directed means)
    use_median: bool = True  # the per-frame descriptor: median point (paper) or mean point (authors)
    families: Families = CONFUSABLE  # classes that match each other (chair <-> couch, backpack <-> handbag)
    # ours (issue 12): the Chamfer gate of an object widens with the block's pose uncertainty and with the drift
    # the camera's motion since its last sighting may carry (odometer.py): per metre walked and per degree turned
    drift_per_m: float = 0.02
    drift_deg_per_deg: float = 0.02


def match_score(c: ReidCandidate, t: ReidTarget, params: ReidParams) -> tuple[bool, float, float]:
    """(matches, chamfer distance, box overlap); different classes (of different families) never match.

    The overlap reported is the IoU, or the containment when only that passed its threshold. A target the
    memory saw missing matches by Chamfer distance only (see ReidTarget.missed)."""
    if not compatible(c.class_name, t.class_name, params.families):
        return False, float("inf"), 0.0
    d = chamfer_distance(c.medians, t.medians, params.chamfer_mode)
    ok = d <= params.chamfer_threshold_m + t.slack_m
    overlap = 0.0
    if params.use_iou and not t.missed:
        overlap = box_iou(c.box_min, c.box_max, t.box_min, t.box_max)
        ok = ok or overlap >= params.iou_threshold
        if not ok and params.containment_threshold is not None:
            contained = box_containment(c.box_min, c.box_max, t.box_min, t.box_max, params.containment_margin_m)
            if contained >= params.containment_threshold:
                ok, overlap = True, contained
    return ok, d, overlap


def assign_reid(candidates: list[ReidCandidate], targets: list[ReidTarget], params: ReidParams) -> list[int | None]:
    """One-to-one matching, best pairs first (smallest Chamfer distance, then largest IoU, then lowest ids)."""
    pairs = []
    for i, c in enumerate(candidates):
        for t in targets:
            ok, d, overlap = match_score(c, t, params)
            if ok:
                pairs.append((d, -overlap, i, t.object_id))
    pairs.sort()
    result: list[int | None] = [None] * len(candidates)
    taken: set[int] = set()
    for _, _, i, oid in pairs:
        if result[i] is None and oid not in taken:
            result[i] = oid
            taken.add(oid)
    return result
