"""Is the depth scale plausible? A RealSense folder (millimetres) read with TUM's 1/5000 comes out 5x too near.

Before writing, a few depth images (first, middle, last) are read and their median valid depth in metres is
compared with what an indoor handheld RGB-D capture sees. Outside that range the converter warns and says
which common scale would give a plausible median.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

TUM_DEPTH_SCALE = 5000.0  # TUM depth PNG units per metre
COMMON_SCALES = (1000.0, 5000.0, 4000.0, 10000.0)  # mm (RealSense, Azure Kinect, 7-Scenes), TUM, others
PLAUSIBLE_MEDIAN_M = (0.25, 6.0)  # indoor handheld capture: the median surface is this far away
SAMPLE_IMAGES = 3


def sample_paths(paths: list[Path]) -> list[Path]:
    """First, middle and last (fewer when the sequence is short)."""
    if not paths:
        return []
    picks = sorted({0, len(paths) // 2, len(paths) - 1})[:SAMPLE_IMAGES]
    return [paths[i] for i in picks]


def median_raw_depth(paths: list[Path]) -> float | None:
    """Median of the nonzero raw values over the sampled 16-bit depth images; None when nothing is readable."""
    import cv2

    values = []
    for path in sample_paths(paths):
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None or raw.dtype != np.uint16:
            continue  # the writer's full check names the bad file
        valid = raw[raw > 0]
        if valid.size:
            values.append(valid)
    if not values:
        return None
    return float(np.median(np.concatenate(values)))


def depth_scale_warning(median_raw: float | None, scale: float, flag: str = "--depth-scale") -> str | None:
    """A warning line when `median_raw / scale` metres is implausible, or None."""
    if median_raw is None:
        return None
    median_m = median_raw / scale
    low, high = PLAUSIBLE_MEDIAN_M
    if low <= median_m <= high:
        return None
    better = [s for s in COMMON_SCALES if s != scale and low <= median_raw / s <= high]
    hint = (f"; with {flag} {better[0]:g} it would be {median_raw / better[0]:.3f} m" if better else "")
    return (f"depth looks implausible: median {median_m:.3f} m with {flag} {scale:g} (depth units per metre), "
            f"expected {low}-{high} m for an indoor capture{hint}")
