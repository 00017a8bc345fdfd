"""Pose channels: per-frame translation / rotation differences, optionally after aligning B onto A."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenevggt.eval.alignment import Alignment, align_positions

from .run_data import Poses


@dataclass
class PoseDiff:
    matched: int
    only_a: list[int]  # frame times present in A only
    only_b: list[int]
    max_trans_m: float
    rms_trans_m: float
    max_rot_deg: float
    rms_rot_deg: float
    worst_time_ns: int | None
    alignment: Alignment


def rotation_angle_deg(R: np.ndarray) -> np.ndarray:
    """Angles of a stack of rotation matrices, exactly 0 for an exactly symmetric (e.g. identical-pose) product.

    atan2(|skew part|, (trace - 1) / 2) rather than arccos of the trace: arccos turns the last bit of rounding
    in a trace of 3 into ~1e-6 degrees, and is inaccurate near 0 and 180 degrees.
    """
    R = np.asarray(R, dtype=np.float64)
    sin_axis = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
                        axis=-1) / 2.0
    cos = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.degrees(np.arctan2(np.linalg.norm(sin_axis, axis=-1), cos))


def compare_poses(a: Poses, b: Poses, align: str = "none") -> PoseDiff:
    """Frames are matched by exact timestamp (replays of one input share frame times)."""
    common, ia, ib = np.intersect1d(a.times_ns, b.times_ns, return_indices=True)
    only_a = sorted(set(a.times_ns.tolist()) - set(common.tolist()))
    only_b = sorted(set(b.times_ns.tolist()) - set(common.tolist()))
    if len(common) == 0:
        return PoseDiff(0, only_a, only_b, float("inf"), float("inf"), float("inf"), float("inf"), None,
                        Alignment.identity())
    Ta, Tb = a.matrices[ia], b.matrices[ib]
    alignment = align_positions(Tb[:, :3, 3], Ta[:, :3, 3], align) if align != "none" else Alignment.identity()
    if align == "none":  # no arithmetic on B at all: identical runs give exactly 0
        pb, Rb = Tb[:, :3, 3], Tb[:, :3, :3]
    else:
        pb = alignment.apply(Tb[:, :3, 3])
        Rb = np.einsum("ij,njk->nik", alignment.R, Tb[:, :3, :3])
    trans = np.linalg.norm(Ta[:, :3, 3] - pb, axis=1)
    rot = rotation_angle_deg(np.einsum("nji,njk->nik", Ta[:, :3, :3], Rb))
    worst = int(np.argmax(trans))
    return PoseDiff(len(common), only_a, only_b, float(trans.max()), float(np.sqrt(np.mean(trans ** 2))),
                    float(rot.max()), float(np.sqrt(np.mean(rot ** 2))), int(common[worst]), alignment)
