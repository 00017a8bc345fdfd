"""Rotations, written once: matrices and quaternions (x, y, z, w), their angles, and their average.

The contract needs the conversions to encode poses; alignment, smoothing, the tracker and the evaluation
need the angle and the chordal mean. Everything lives here, on the ground floor, so converters and the
pipeline use the same code.
"""

from __future__ import annotations

from typing import Literal

import numpy as np


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """The nearest rotation matrix (SVD), so slightly skewed poses (KinectFusion) become valid."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=np.float64))
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(U @ Vt))
    return U @ D @ Vt


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Shepperd's method: numerically stable for every rotation; returns w >= 0."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        xyzw = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        xyzw = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        xyzw = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        xyzw = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    q = np.array(xyzw)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def pose_matrix(translation: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(quat_xyzw)
    T[:3, 3] = translation
    return T


def chordal_mean(rotations: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Weighted chordal L2 mean of rotations [N,3,3]: argmin_R sum w_i ||R - R_i||_F^2 (projection onto SO(3))."""
    rotations = np.asarray(rotations, dtype=np.float64)
    w = np.ones(len(rotations)) if weights is None else np.asarray(weights, dtype=np.float64)
    return orthonormalize(np.einsum("i,ijk->jk", w, rotations))


def rotation_angle(R: np.ndarray) -> float:
    """Angle in radians of one rotation matrix (arccos of the clipped trace)."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def rotation_angles_deg(R: np.ndarray, method: Literal["arccos", "atan2"] = "arccos") -> np.ndarray:
    """Angles in degrees of a stack of rotation matrices [..., 3, 3].

    "arccos": arccos of the clipped trace, evo's formula (the trajectory metrics match evo with it).
    "atan2": atan2(|skew part|, (trace - 1) / 2), exactly 0 for an exactly symmetric product such as two
    identical poses; arccos turns the last bit of rounding in a trace of 3 into ~1e-6 degrees and is
    inaccurate near 0 and 180 degrees.
    """
    R = np.asarray(R, dtype=np.float64)
    cos = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    if method == "arccos":
        return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    if method == "atan2":
        sin_axis = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
                            axis=-1) / 2.0
        return np.degrees(np.arctan2(np.linalg.norm(sin_axis, axis=-1), cos))
    raise ValueError(f"rotation angle method {method!r}: expected 'arccos' or 'atan2'")


def relative_rotation_angles_deg(R_a: np.ndarray, R_b: np.ndarray,
                                 method: Literal["arccos", "atan2"] = "arccos") -> np.ndarray:
    """Angles in degrees of R_a[i]^T R_b[i] for stacks [N,3,3]: how far each pair of rotations is apart."""
    return rotation_angles_deg(np.einsum("nji,njk->nik", R_a, R_b), method)
