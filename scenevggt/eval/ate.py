"""Absolute and relative trajectory error (translation and rotation parts), following evo's definitions.

ATE: associate by timestamp, align the estimate onto the reference (Umeyama: sim3 with scale, se3,
or none), error_i = |p_ref,i - p_est,i|; rotation: the angle of R_ref,i^T R_est,i (evo's APE with
`rotation_angle_deg`). RPE: on the associated, aligned pair, for consecutive index pairs (i, i + delta):
E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j), error = |translation of E| and the angle of its rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_schemas.transforms import relative_rotation_angles_deg, rotation_angles_deg

from .alignment import Alignment, align_positions
from .association import associate_trajectories
from .statistics import error_statistics
from .trajectory import Trajectory


@dataclass
class AteResult:
    stats: dict[str, float]  # rmse, mean, median, std, min, max, sse
    errors: np.ndarray  # per pair, metres
    pairs: int
    alignment: Alignment
    reference: Trajectory  # associated
    estimate: Trajectory  # associated and aligned
    estimate_poses: int  # before association
    max_diff: float
    rotation_stats: dict[str, float] | None = None  # degrees
    rotation_errors_deg: np.ndarray | None = None
    estimate_raw_positions: np.ndarray | None = None  # associated, before the alignment (for another fit)


@dataclass
class RpeResult:
    stats: dict[str, float]
    errors: np.ndarray
    pairs: int
    delta: int
    rotation_stats: dict[str, float] | None = None  # degrees per `delta` frames
    rotation_errors_deg: np.ndarray | None = None


def compute_ate(reference: Trajectory, estimate: Trajectory, alignment: str = "sim3", max_diff: float = 0.01,
                offset: float = 0.0) -> AteResult:
    ref, est = associate_trajectories(reference, estimate, max_diff, offset)
    align = align_positions(est.positions, ref.positions, alignment)
    est_aligned = est.transformed(align.R, align.t, align.scale)
    errors = np.linalg.norm(ref.positions - est_aligned.positions, axis=1)
    rot = relative_rotation_angles_deg(ref.rotations(), est_aligned.rotations())
    return AteResult(error_statistics(errors), errors, len(errors), align, ref, est_aligned, len(estimate), max_diff,
                     error_statistics(rot), rot, est.positions.copy())


def _relative(Ti: np.ndarray, Tj: np.ndarray) -> np.ndarray:
    return np.linalg.inv(Ti) @ Tj


def compute_rpe(reference: Trajectory, estimate: Trajectory, delta: int = 1) -> RpeResult:
    """Both trajectories already associated (same length) and aligned (see `AteResult`)."""
    if len(reference) != len(estimate):
        raise ValueError("RPE needs associated trajectories of equal length")
    if delta < 1 or len(reference) <= delta:
        raise ValueError(f"RPE with delta {delta} needs more than {delta} poses, got {len(reference)}")
    Q, P = reference.poses(), estimate.poses()
    errors, rotations = [], []
    for i in range(0, len(Q) - delta, delta):
        j = i + delta
        E = np.linalg.inv(_relative(Q[i], Q[j])) @ _relative(P[i], P[j])
        errors.append(np.linalg.norm(E[:3, 3]))
        rotations.append(E[:3, :3])
    errors = np.array(errors)
    rot = rotation_angles_deg(np.array(rotations).reshape(-1, 3, 3))
    return RpeResult(error_statistics(errors), errors, len(errors), delta, error_statistics(rot), rot)
