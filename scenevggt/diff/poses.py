"""Pose channels: per-frame translation / rotation differences, optionally after aligning B onto A."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_schemas.transforms import relative_rotation_angles_deg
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
    # atan2: exactly 0 for identical poses (arccos turns the last bit of rounding into ~1e-6 degrees)
    rot = relative_rotation_angles_deg(Ta[:, :3, :3], Rb, method="atan2")
    worst = int(np.argmax(trans))
    return PoseDiff(len(common), only_a, only_b, float(trans.max()), float(np.sqrt(np.mean(trans ** 2))),
                    float(rot.max()), float(np.sqrt(np.mean(rot ** 2))), int(common[worst]), alignment)
