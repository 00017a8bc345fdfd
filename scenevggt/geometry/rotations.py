"""Rotation averaging used by alignment and smoothing: the chordal L2 mean (projection onto SO(3))."""

from __future__ import annotations

import numpy as np

from data_schemas.transforms import orthonormalize


def chordal_mean(rotations: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Weighted chordal mean of rotations [N,3,3]: argmin_R sum w_i ||R - R_i||_F^2."""
    rotations = np.asarray(rotations, dtype=np.float64)
    w = np.ones(len(rotations)) if weights is None else np.asarray(weights, dtype=np.float64)
    return orthonormalize(np.einsum("i,ijk->jk", w, rotations))  # projection onto SO(3)


def rotation_angle(R: np.ndarray) -> float:
    """Angle in radians of a rotation matrix."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
