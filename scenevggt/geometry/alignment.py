"""Aligning a list's extrinsics to the global map through the shared keyframes (paper, Global alignment).

Extrinsics E are world-to-camera. The backend gives E_j^current in the list's own frame; the right
multiplication E_j Delta moves the whole list into the world while keeping intra-list relative poses.
"""

from __future__ import annotations

import numpy as np

from data_schemas.transforms import chordal_mean


def reference_delta(E_current_ref: np.ndarray, E_ref: np.ndarray) -> np.ndarray:
    """Paper: Delta = (E_ref^current)^-1 E_ref, so that E_ref^current Delta = E_ref exactly."""
    return np.linalg.inv(E_current_ref) @ E_ref


def robust_delta(E_current: np.ndarray, E_global: np.ndarray) -> np.ndarray:
    """All shared keyframes: X_j = (E_cur,j)^-1 E_ref,j; chordal mean of rotations, median of translations."""
    X = np.einsum("nij,njk->nik", np.linalg.inv(E_current), E_global)
    delta = np.eye(4)
    delta[:3, :3] = chordal_mean(X[:, :3, :3])
    delta[:3, 3] = np.median(X[:, :3, 3], axis=0)
    return delta


def apply_delta(E: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """E_j <- E_j Delta for every frame of the list."""
    return np.einsum("nij,jk->nik", E, delta)


def scale_extrinsics(E: np.ndarray, s: float) -> np.ndarray:
    """[R | s t]: the translation part follows the depth scale."""
    out = np.array(E, dtype=np.float64, copy=True)
    out[:, :3, 3] *= s
    return out
