"""Query points for the track call: a uniform grid restricted to the first frame's masks (paper)."""

from __future__ import annotations

import math

import numpy as np

from .masks import InstanceMask


def _grid_in_mask(mask: np.ndarray, step: int) -> np.ndarray:
    h, w = mask.shape
    off = step // 2
    ys, xs = np.mgrid[off:h:step, off:w:step]
    keep = mask[ys, xs]
    return np.stack([xs[keep], ys[keep]], axis=1)


def grid_query_points(masks: list[InstanceMask], step: int, min_points: int,
                      max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 [N, 2] as (x, y) pixels, owner int [N] = index of the mask each point samples).

    A mask too small for the grid gets a finer grid of its own (so small objects such as bags still
    carry votes); the total is thinned evenly, per mask, to at most `max_points`.
    """
    per_mask = []
    for m in masks:
        pts = _grid_in_mask(m.mask, step)
        if len(pts) < min_points:
            fine = max(1, int(math.sqrt(max(m.area, 1) / max(min_points, 1))))
            if fine < step:
                pts = _grid_in_mask(m.mask, fine)
            if len(pts) == 0:
                ys, xs = np.nonzero(m.mask)
                if len(xs):
                    pick = np.linspace(0, len(xs) - 1, min(len(xs), max(min_points, 1))).astype(int)
                    pts = np.stack([xs[pick], ys[pick]], axis=1)
                else:
                    pts = np.zeros((0, 2), int)
        per_mask.append(pts)
    total = sum(len(p) for p in per_mask)
    if total > max_points > 0:
        ratio = max_points / total
        per_mask = [p[np.linspace(0, len(p) - 1, max(1, int(len(p) * ratio))).astype(int)] if len(p) else p
                    for p in per_mask]
    points = [p for p in per_mask if len(p)]
    if not points:
        return np.zeros((0, 2), np.float32), np.zeros(0, np.int64)
    owner = np.concatenate([np.full(len(p), i, np.int64) for i, p in enumerate(per_mask) if len(p)])
    return np.concatenate(points).astype(np.float32), owner
