"""Bounded per-object point sets: deterministic subsampling with the configured seed."""

from __future__ import annotations

import numpy as np


def capped_union(existing: np.ndarray, new: np.ndarray, cap: int, rng: np.random.Generator) -> np.ndarray:
    """existing ∪ new, randomly thinned to at most `cap` points (order kept, so the result is reproducible)."""
    points = new if existing.size == 0 else (existing if new.size == 0 else np.concatenate([existing, new]))
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if len(points) <= cap:
        return points
    keep = np.sort(rng.choice(len(points), size=cap, replace=False))
    return points[keep]


def seeded_rng(seed: int, *keys: int) -> np.random.Generator:
    """One generator per (seed, object, block): results do not depend on processing order elsewhere."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, *[int(k) & 0xFFFFFFFF for k in keys]])
