"""Timestamp association of two trajectories, as evo's `associate_trajectories` (nearest time).

Start from the trajectory with fewer poses so none of its poses is lost; for each of its stamps take the
nearest stamp of the other (ties go to the earlier one), keep the pair if |dt| <= max_diff. Not
one-to-one: a pose of the longer trajectory can be used twice.
"""

from __future__ import annotations

import numpy as np

from scenevggt.errors import ScenevggtError

from .trajectory import Trajectory


class AssociationError(ScenevggtError):
    """No timestamps of the two trajectories match within the allowed difference."""


def matching_indices(stamps_1: np.ndarray, stamps_2: np.ndarray, max_diff: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices (into 1, into 2) of the nearest stamps of sorted `stamps_2` for each of `stamps_1`."""
    s1 = np.asarray(stamps_1, dtype=np.float64)
    s2 = np.asarray(stamps_2, dtype=np.float64)
    if len(s2) == 0 or len(s1) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if np.any(np.diff(s2) < 0):
        order = np.argsort(s2, kind="stable")
        i1, i2 = matching_indices(s1, s2[order], max_diff)
        return i1, order[i2]
    upper = np.clip(np.searchsorted(s2, s1, side="right"), 0, len(s2) - 1)
    lower = upper - 1
    diff_up = s2[upper] - s1
    diff_lo = np.where(lower >= 0, s1 - s2[np.maximum(lower, 0)], np.inf)
    take_up = (diff_up <= max_diff) & (diff_up < diff_lo)
    take_lo = ~take_up & (diff_lo <= max_diff) & (diff_lo <= diff_up)
    in_range = (s1 >= s2[0] - max_diff) & (s1 <= s2[-1] + max_diff)
    keep = in_range & (take_up | take_lo)
    chosen = np.where(take_up, upper, lower)
    idx1 = np.flatnonzero(keep)
    return idx1.astype(np.int64), chosen[keep].astype(np.int64)


def associate_trajectories(ref: Trajectory, est: Trajectory, max_diff: float = 0.01,
                           offset: float = 0.0) -> tuple[Trajectory, Trajectory]:
    """Synchronised copies (same length) of `ref` and `est`; `offset` is added to est's stamps."""
    est_stamps = est.timestamps + offset
    est_longer = len(est) > len(ref)
    if est_longer:
        i_short, i_long = matching_indices(ref.timestamps, est_stamps, max_diff)
        i_ref, i_est = i_short, i_long
    else:
        i_short, i_long = matching_indices(est_stamps, ref.timestamps, max_diff)
        i_est, i_ref = i_short, i_long
    if len(i_ref) == 0:
        raise AssociationError(f"no matching timestamps between {ref.name or 'reference'} and "
                               f"{est.name or 'estimate'} within {max_diff} s (offset {offset} s)")
    return ref.subset(i_ref), est.subset(i_est)
