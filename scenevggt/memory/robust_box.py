"""Robust axis-aligned boxes: outliers out first, then quantiles.

Why: an object's point set gathers stray points (mask bleed, depth noise, a pose error in one block).
Quantiles alone follow them once they exceed the quantile's share; a box that grew to 2 m then swallows
the neighbouring seat in re-identification and duplicate merging.
"""

from __future__ import annotations

import numpy as np


def inlier_points(points: np.ndarray, k: float = 3.0, min_spread_m: float = 0.05) -> np.ndarray:
    """Points whose distance to the per-axis median is at most k x the median such distance (at least
    k x min_spread_m, so a compact object keeps its points)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 8:
        return pts
    dist = np.linalg.norm(pts - np.median(pts, axis=0), axis=1)
    limit = k * max(float(np.median(dist)), min_spread_m)
    return pts[dist <= limit]


def robust_box(points: np.ndarray, quantile: float, k: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) over the [q, 1-q] quantiles of the inlier points (k <= 0: all points)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        nan = np.full(3, np.nan)
        return nan, nan
    if k > 0:
        pts = inlier_points(pts, k)
    if quantile <= 0:
        return pts.min(axis=0), pts.max(axis=0)
    lo, hi = np.quantile(pts, [quantile, 1.0 - quantile], axis=0)
    return lo, hi
