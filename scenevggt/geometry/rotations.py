"""Rotation averaging used by alignment and smoothing: the chordal L2 mean (projection onto SO(3))."""

from __future__ import annotations

import numpy as np


def project_to_so3(M: np.ndarray) -> np.ndarray:
    """Nearest rotation to a 3x3 matrix in the Frobenius norm (SVD with the determinant fix)."""
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def chordal_mean(rotations: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Weighted chordal mean of rotations [N,3,3]: argmin_R sum w_i ||R - R_i||_F^2."""
    rotations = np.asarray(rotations, dtype=np.float64)
    w = np.ones(len(rotations)) if weights is None else np.asarray(weights, dtype=np.float64)
    return project_to_so3(np.einsum("i,ijk->jk", w, rotations))


def rotation_angle(R: np.ndarray) -> float:
    """Angle in radians of a rotation matrix."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
