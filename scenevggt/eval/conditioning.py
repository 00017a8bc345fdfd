"""Is a trajectory alignment trustworthy? Positions that are clustered or collinear leave its rotation free.

Umeyama fits the rotation from the spread of the matched positions. When that spread, across its second
principal direction, is not large compared with the residual noise (the ATE RMSE), the rotation is fitted
to noise: on 10 frames of 7-Scenes (5 mm of camera motion, 1.8 mm residual) it comes out 57 degrees off,
and a map that matches the ground truth within millimetres scores 0.5 m. Such an alignment is flagged,
and the reconstruction is then anchored on the first pose instead (rigid, scale 1), which needs no spread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .alignment import Alignment
from .trajectory import Trajectory

MAX_ROTATION_UNCERTAINTY_RAD = 0.05  # ~3 degrees: residual / spread above this leaves the rotation free
MIN_SPREAD_M = 1e-6  # below this the positions are one point or one line, whatever the noise


@dataclass(frozen=True)
class Conditioning:
    spread_m: float  # RMS spread of the reference positions along their second principal direction
    residual_m: float  # ATE RMSE after the alignment
    rotation_uncertainty_rad: float  # residual / spread: how far noise can turn the fitted rotation
    ill_conditioned: bool

    def warning(self) -> str | None:
        if not self.ill_conditioned:
            return None
        return (f"the trajectory alignment is ill-conditioned: the positions are clustered or collinear "
                f"(spread {self.spread_m * 1000:.2f} mm off their main line vs {self.residual_m * 1000:.2f} "
                f"mm residual), so its rotation is not determined by the data")


def alignment_conditioning(reference_positions: np.ndarray, residual_rmse_m: float, kind: str) -> Conditioning:
    """Judge the alignment fitted to `reference_positions` (N x 3) with ATE RMSE `residual_rmse_m`."""
    positions = np.asarray(reference_positions, dtype=np.float64).reshape(-1, 3)
    if kind == "none" or len(positions) == 0:
        return Conditioning(float("nan"), residual_rmse_m, 0.0, False)
    centred = positions - positions.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    spread = float(singular[1] / np.sqrt(len(positions))) if len(singular) > 1 else 0.0
    uncertainty = residual_rmse_m / spread if spread > 0 else float("inf")
    ill = spread < MIN_SPREAD_M or uncertainty > MAX_ROTATION_UNCERTAINTY_RAD
    return Conditioning(spread, float(residual_rmse_m), float(uncertainty), ill)


def anchor_on_first_pose(reference: Trajectory, aligned_estimate: Trajectory, alignment: Alignment) -> Alignment:
    """The rigid map (scale 1) that puts the estimate's first pose exactly on the reference's first pose.

    `aligned_estimate` is the associated estimate after `alignment`; its first pose is taken back to the
    estimate's own frame first, so the result applies to raw estimate points, as `alignment` does.
    """
    R_al, p_al = aligned_estimate.rotations()[0], aligned_estimate.positions[0]
    R_est0 = alignment.R.T @ R_al
    p_est0 = alignment.R.T @ (p_al - alignment.t) / alignment.scale
    R_ref0, p_ref0 = reference.rotations()[0], reference.positions[0]
    R = R_ref0 @ R_est0.T
    return Alignment(R, p_ref0 - R @ p_est0, 1.0, "first-pose")
