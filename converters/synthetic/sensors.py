"""Sensor imperfections on top of the perfect render: depth noise, phone-LiDAR holes, image noise.

All noise is drawn from a generator seeded by (seed, frame index, stream), so any frame can be
regenerated alone and a run is reproducible. Depth noise is relative: sigma(z) = S * z.
A phone depth map (ARKit-like) also loses pixels beyond its range, at depth discontinuities (mixed
pixels a LiDAR rejects) and at random (about 0.5 %); lost pixels are NaN (written as NaN in 32FC1).
Every stored depth is rounded to 2^-13 m (0.12 mm), clean or not.
"""

from __future__ import annotations

import numpy as np

DEPTH_QUANTUM_M = 2.0 ** -13  # 0.12 mm: invisible to any consumer, and it lets lz4 shrink the depth ~7x
PHONE_MAX_RANGE_M = 5.5
PHONE_DROPOUT = 0.005
EDGE_JUMP_REL = 0.06  # a neighbour this much nearer / farther (relative) marks a discontinuity

_DEPTH_STREAM, _IMAGE_STREAM = 1, 2


def frame_rng(seed: int, index: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, index, stream])


def depth_edges(depth: np.ndarray) -> np.ndarray:
    """Pixels next to a depth jump (4-neighbourhood)."""
    z = np.nan_to_num(depth, nan=0.0)
    edge = np.zeros(depth.shape, dtype=bool)
    jump_x = np.abs(np.diff(z, axis=1)) > EDGE_JUMP_REL * np.maximum(z[:, 1:], z[:, :-1])
    jump_y = np.abs(np.diff(z, axis=0)) > EDGE_JUMP_REL * np.maximum(z[1:], z[:-1])
    edge[:, 1:] |= jump_x
    edge[:, :-1] |= jump_x
    edge[1:] |= jump_y
    edge[:-1] |= jump_y
    return edge


def quantise_depth(depth: np.ndarray) -> np.ndarray:
    """Round to DEPTH_QUANTUM_M (exact binary fractions: the float32 mantissa ends in zeros, which compresses)."""
    return (np.rint(depth * np.float32(1 / DEPTH_QUANTUM_M)) * np.float32(DEPTH_QUANTUM_M)).astype(np.float32)


def degrade_depth(depth: np.ndarray, sigma_rel: float, phone: bool, seed: int, index: int) -> np.ndarray:
    """The stored depth: quantised, plus noise and (phone) holes when asked for."""
    out = depth.astype(np.float32, copy=True)
    if sigma_rel <= 0 and not phone:
        return quantise_depth(out)
    rng = frame_rng(seed, index, _DEPTH_STREAM)
    if sigma_rel > 0:
        out *= (1.0 + sigma_rel * rng.standard_normal(out.shape)).astype(np.float32)
    if phone:
        lost = depth_edges(depth) | ~(depth <= PHONE_MAX_RANGE_M) | (rng.random(out.shape) < PHONE_DROPOUT)
        out[lost] = np.nan
    out[~(out > 0)] = np.nan
    return quantise_depth(out)


def phone_confidence(depth: np.ndarray) -> np.ndarray:
    """ARKit-style confidence (0 low, 1 medium, 2 high): falls with range and at edges; 0 where lost."""
    conf = np.full(depth.shape, 2, dtype=np.uint8)
    conf[depth > 3.5] = 1
    conf[depth > 4.5] = 0
    conf[depth_edges(depth)] = np.minimum(conf[depth_edges(depth)], 1)
    conf[~np.isfinite(depth)] = 0
    return conf


def noisy_image(rgb: np.ndarray, sigma: float, seed: int, index: int) -> np.ndarray:
    if sigma <= 0:
        return rgb
    rng = frame_rng(seed, index, _IMAGE_STREAM)
    noisy = rgb.astype(np.float32) + sigma * rng.standard_normal(rgb.shape, dtype=np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
