"""Instance tracking within one list (previous keyframes + block) with the backend's point tracks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from scenevggt.block_types import TrackResult
from scenevggt.memory.class_families import CONFUSABLE, Families, majority

from .masks import InstanceMask, label_image
from .query_points import grid_query_points
from .voting import count_votes, mutual_assignment


@dataclass
class Tracklet:
    """One instance of the list's first frame followed through the list."""

    index: int  # its mask index in frame 0
    class_name: str  # the class most of its masks carry (score-weighted; ties: frame 0's)
    masks: list[int | None]  # per list frame: the mask assigned to it, None = empty state (no support)
    class_votes: dict[str, float] | None = None  # summed mask scores per class over its masks


@dataclass
class ListTracking:
    tracklets: list[Tracklet]
    assignment: list[np.ndarray]  # per list frame: tracklet index of each mask, -1 = untracked
    labels: list[np.ndarray]  # per list frame: int32 label image (mask index + 1)
    num_query_points: int
    num_kept_points: int


@dataclass
class TrackingParams:
    """Query points and voting; also the config section [semantics.tracking]."""

    grid_step_px: int = 16  # uniform grid on colour pixels (authors: 20 px on the 518-wide model input)
    min_query_points: int = 8  # a mask with fewer grid points gets a finer grid of its own
    max_query_points: int = 4000  # bounds the track call's cost
    track_conf_threshold: float = 0.1  # paper and authors: keep tracked points with confidence > 0.1
    min_votes: int = 1  # a mask needs at least this many supporting points to take a tracklet
    families: Families = CONFUSABLE  # masks of a confusable class may join a tracklet (class_families.py)


def track_list(masks: list[list[InstanceMask]], shape: tuple[int, int],
               track: Callable[[np.ndarray], TrackResult], params: TrackingParams) -> ListTracking:
    """New tracklets only from frame 0's masks; other frames' masks join one by mutual voting or stay untracked."""
    num_frames = len(masks)
    labels = [label_image(m, shape) for m in masks]
    first = masks[0] if masks else []
    tracklets = [Tracklet(i, m.class_name, [i] + [None] * (num_frames - 1)) for i, m in enumerate(first)]
    assignment = [np.full(len(m), -1, dtype=np.int64) for m in masks]
    if num_frames:
        assignment[0] = np.arange(len(first), dtype=np.int64)
    query, owner = grid_query_points(first, params.grid_step_px, params.min_query_points, params.max_query_points)
    kept_total = 0
    if num_frames > 1 and len(query):
        result = track(query)
        h, w = shape
        classes = [t.class_name for t in tracklets]
        for s in range(1, num_frames):
            pts = np.asarray(result.points[s], dtype=np.float64)
            conf = np.asarray(result.confidence[s], dtype=np.float64)
            x, y = np.round(pts[:, 0]).astype(np.int64), np.round(pts[:, 1]).astype(np.int64)
            ok = (conf > params.track_conf_threshold) & (x >= 0) & (x < w) & (y >= 0) & (y < h)
            ok &= np.isfinite(pts).all(axis=1)
            kept_total += int(ok.sum())
            point_labels = np.full(len(query), -1, dtype=np.int64)
            point_labels[ok] = labels[s][y[ok], x[ok]] - 1
            votes = count_votes(point_labels, owner, len(masks[s]), len(tracklets))
            assignment[s] = mutual_assignment(votes, [m.class_name for m in masks[s]], classes, params.min_votes,
                                              params.families)
            for m_idx, t_idx in enumerate(assignment[s]):
                if t_idx >= 0:
                    tracklets[t_idx].masks[s] = m_idx
    for t in tracklets:
        t.class_votes = {}
        for s, mask_index in enumerate(t.masks):
            if mask_index is not None:
                m = masks[s][mask_index]
                t.class_votes[m.class_name] = t.class_votes.get(m.class_name, 0.0) + float(m.score)
        t.class_name = majority(t.class_votes, t.class_name)
    return ListTracking(tracklets, assignment, labels, len(query), kept_total)
