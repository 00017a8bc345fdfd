"""Metric scale of a list: masked least squares per frame, median over the list (paper, Global alignment).

s_j = argmin_s ||M_j (s D_model,j - D_ref,j)||^2 = sum(D_model D_ref) / sum(D_model^2) over the mask.
The reference depth is sensor depth (metric mode) or, in monocular mode, the previous list's already
scaled depth of the shared keyframes, which chains one scale through the whole sequence.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def confidence_mask(conf: np.ndarray, threshold: float = 1.1, drop_fraction: float = 0.1) -> np.ndarray:
    """conf > threshold, then drop the lowest `drop_fraction` of what remains (authors' VGGT mask)."""
    conf = np.asarray(conf)
    mask = np.isfinite(conf) & (conf > threshold)
    if drop_fraction > 0 and mask.any():
        values = conf[mask]
        if len(values) > 65536:  # a regular subsample estimates the quantile well at a fraction of the cost
            values = values[:: len(values) // 65536]
        cut = np.quantile(values, drop_fraction)
        mask &= conf >= cut
    return mask


def frame_scale(model_depth: np.ndarray, reference_depth: np.ndarray, mask: np.ndarray) -> float:
    """Least-squares s with s * model ~ reference over the mask; NaN when nothing is usable."""
    m = mask & np.isfinite(model_depth) & np.isfinite(reference_depth) & (model_depth > 0)
    if not m.any():
        return float("nan")
    a = model_depth[m].astype(np.float64)
    b = reference_depth[m].astype(np.float64)
    denom = float(np.dot(a, a))
    return float(np.dot(a, b) / denom) if denom > 0 else float("nan")


def sensor_mask(sensor_depth: np.ndarray, near: float, far: float) -> np.ndarray:
    d = np.asarray(sensor_depth)
    return np.isfinite(d) & (d >= near) & (d <= far)


def list_scale(model_depths: np.ndarray | Sequence[np.ndarray], reference_depths: np.ndarray | Sequence[np.ndarray],
               masks: np.ndarray | Sequence[np.ndarray]) -> tuple[float, np.ndarray]:
    """Median of the per-frame scales (frames without a usable mask are skipped). Returns (s, s_j)."""
    per_frame = np.array([frame_scale(d, r, m) for d, r, m in zip(model_depths, reference_depths, masks)])
    good = per_frame[np.isfinite(per_frame) & (per_frame > 0)]
    return (float(np.median(good)) if len(good) else float("nan")), per_frame
