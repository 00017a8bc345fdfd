"""The ground truth's world placed in ours, as a viewer transform: eval's rigid fit, exported.

Why: the estimate and the ground truth live in different worlds (ATE of metres before alignment), so in
Foxglove they never overlap. The replay publishes `world -> gt_world` from the SE3 Umeyama fit that
`eval --align se3` computes (raw poses onto ground-truth positions, frames matched by time), and each
frame's error after it. SE3, not Sim3: a viewer transform has no scale.
"""

from __future__ import annotations

import numpy as np

from data_schemas.transforms import rotation_angle

from .alignment import AlignmentError, align_positions


def groundtruth_fit(pairs: list[tuple[int, np.ndarray, np.ndarray]]
                    ) -> tuple[np.ndarray, list[tuple[int, float, float]]] | None:
    """From (time, T_world_camera, T_gtworld_camera) pairs: T_world_gtworld and per frame (time, translation
    error m, rotation error deg) after the fit; None when the fit is impossible (under 3 pairs, degenerate)."""
    if len(pairs) < 3:
        return None
    est = np.array([p[1][:3, 3] for p in pairs])
    gt = np.array([p[2][:3, 3] for p in pairs])
    try:
        fit = align_positions(est, gt, "se3")
    except AlignmentError:
        return None
    T_gtworld_world = np.eye(4)
    T_gtworld_world[:3, :3], T_gtworld_world[:3, 3] = fit.R, fit.t
    errors = []
    for t, T_est, T_gt in pairs:
        aligned = T_gtworld_world @ T_est
        trans = float(np.linalg.norm(aligned[:3, 3] - T_gt[:3, 3]))
        errors.append((int(t), trans, float(np.degrees(rotation_angle(T_gt[:3, :3].T @ aligned[:3, :3])))))
    return np.linalg.inv(T_gtworld_world), errors
