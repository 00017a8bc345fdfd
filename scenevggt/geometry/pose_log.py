"""An append-only table of per-frame integers and rigid poses, kept in growing numpy arrays.

What a run keeps for every frame until its end (the final trajectory) costs about a hundred bytes a frame this
way (3x4 float64 rows), not a few Python objects of several hundred: an hour at 30 Hz is a few megabytes.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


class PoseLog:
    def __init__(self, ints: int, poses: int) -> None:
        self._ints = np.zeros((256, ints), np.int64)
        self._poses = np.zeros((256, poses, 3, 4))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(self, ints: Sequence[int], poses: Sequence[np.ndarray]) -> None:
        """One row: the integers, and rigid 4x4 poses (their last row is [0, 0, 0, 1], not stored)."""
        if self._n == len(self._ints):
            self._ints = np.concatenate([self._ints, np.zeros_like(self._ints)])
            self._poses = np.concatenate([self._poses, np.zeros_like(self._poses)])
        self._ints[self._n] = ints
        for k, T in enumerate(poses):
            self._poses[self._n, k] = np.asarray(T, dtype=np.float64)[:3]
        self._n += 1

    def ints(self) -> np.ndarray:
        """(rows, ints) int64, a copy."""
        return self._ints[:self._n].copy()

    def poses(self, k: int) -> np.ndarray:
        """The k-th pose of every row, (rows, 4, 4)."""
        out = np.zeros((self._n, 4, 4))
        out[:, :3] = self._poses[:self._n, k]
        out[:, 3, 3] = 1.0
        return out
