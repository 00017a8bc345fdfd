"""Umeyama (1991) least-squares similarity between point sets, as evo's `umeyama_alignment`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenevggt.errors import ScenevggtError

ALIGNMENTS = ("none", "se3", "sim3")


class AlignmentError(ScenevggtError):
    """Too few / degenerate points for the requested alignment."""


@dataclass
class Alignment:
    R: np.ndarray  # 3x3
    t: np.ndarray  # 3
    scale: float
    kind: str  # none | se3 | sim3

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.scale * np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def matrix(self) -> np.ndarray:
        """4x4 similarity (s R | t)."""
        M = np.eye(4)
        M[:3, :3] = self.scale * self.R
        M[:3, 3] = self.t
        return M

    @staticmethod
    def identity() -> "Alignment":
        return Alignment(np.eye(3), np.zeros(3), 1.0, "none")


def umeyama(source: np.ndarray, target: np.ndarray, with_scale: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """R, t, c minimising sum |target_i - (c R source_i + t)|^2; points as rows (N x 3)."""
    x = np.asarray(source, dtype=np.float64)
    y = np.asarray(target, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 2:
        raise AlignmentError(f"point sets must have the same N x d shape, got {x.shape} and {y.shape}")
    n, m = x.shape
    mean_x, mean_y = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mean_x, y - mean_y
    sigma_x = (xc * xc).sum() / n
    cov = yc.T @ xc / n
    U, D, Vt = np.linalg.svd(cov)
    if np.linalg.matrix_rank(cov) < m - 1:
        raise AlignmentError(f"degenerate point set for alignment ({n} points of rank < {m - 1})")
    S = np.eye(m)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[m - 1, m - 1] = -1
    R = U @ S @ Vt
    c = float(np.trace(np.diag(D) @ S) / sigma_x) if with_scale else 1.0
    t = mean_y - c * R @ mean_x
    return R, t, c


def align_positions(source: np.ndarray, target: np.ndarray, kind: str) -> Alignment:
    """The alignment taking `source` (estimate) onto `target` (reference)."""
    if kind not in ALIGNMENTS:
        raise AlignmentError(f"alignment must be one of {', '.join(ALIGNMENTS)}, got {kind!r}")
    if kind == "none":
        return Alignment.identity()
    if len(source) < 3:
        raise AlignmentError(f"{kind} alignment needs at least 3 matched poses, got {len(source)}")
    R, t, c = umeyama(source, target, with_scale=(kind == "sim3"))
    return Alignment(R, t, c, kind)
