"""Curvature-Corrected Moving Average (Steinecker & Wuensche, IV 2023), written from its math.

A moving average pulls a curved path inwards; CCMA estimates, per point, how much a circle of the
local curvature would shrink under the same kernel and pushes the point back out along the normal.
Deterministic: no jitter is added; a zero cross product means zero curvature.
"""

from __future__ import annotations

from math import comb

import numpy as np

MIN_SHRINK = 0.35  # clamp of the normalised MA radius, as in the reference implementation


def kernel(half_width: int, kind: str = "hanning") -> np.ndarray:
    """Normalised symmetric weights of size 2w+1."""
    size = 2 * half_width + 1
    if kind == "uniform":
        w = np.ones(size)
    elif kind == "pascal":
        w = np.array([comb(size - 1, j) for j in range(size)], dtype=np.float64)
    elif kind == "hanning":
        j = np.arange(1, size + 1)
        w = np.sin(np.pi * j / (size + 1)) ** 2
    else:
        raise ValueError(f"unknown CCMA kernel {kind!r}")
    return w / w.sum()


def _convolve_valid(points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    n = len(points) - len(weights) + 1
    out = np.zeros((n, points.shape[1]))
    for q, w in enumerate(weights):
        out += w * points[q:q + n]
    return out


def _curvature(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point of m: curvature kappa, unit binormal, and the central angle between samples."""
    n = len(m)
    kappa = np.zeros(n)
    binormal = np.zeros((n, 3))
    alpha = np.zeros(n)
    if n < 3:
        return kappa, binormal, alpha
    v1 = m[1:-1] - m[:-2]
    v2 = m[2:] - m[1:-1]
    chord = m[2:] - m[:-2]
    cross = np.cross(v1, v2)
    cross_norm = np.linalg.norm(cross, axis=1)
    ok = cross_norm > 1e-15
    radius = np.full(n - 2, np.inf)
    radius[ok] = (np.linalg.norm(v1, axis=1) * np.linalg.norm(v2, axis=1) * np.linalg.norm(chord, axis=1))[ok] / (
        2.0 * cross_norm[ok])
    kappa[1:-1][ok] = 1.0 / radius[ok]
    binormal[1:-1][ok] = cross[ok] / cross_norm[ok, None]
    alpha[1:-1][ok] = np.arcsin(np.clip(np.linalg.norm(chord, axis=1)[ok] / (2.0 * radius[ok]), -1.0, 1.0))
    return kappa, binormal, alpha


def _shrink(alpha: np.ndarray, w_ma: np.ndarray) -> np.ndarray:
    """Radius a unit circle sampled every alpha keeps under the MA kernel (clamped below)."""
    half = len(w_ma) // 2
    r = np.full(alpha.shape, w_ma[half])
    for k in range(1, half + 1):
        r += 2.0 * w_ma[half + k] * np.cos(k * alpha)
    return np.maximum(r, MIN_SHRINK)


def ccma_core(points: np.ndarray, w_ma: int, w_cc: int, kind: str = "hanning", kind_cc: str | None = None,
              cc_mode: bool = True) -> np.ndarray:
    """Unpadded CCMA: output length n - 2(w_ma + w_cc + 1) (n - 2 w_ma without curvature correction)."""
    pts = np.asarray(points, dtype=np.float64)
    kma = kernel(w_ma, kind)
    m = _convolve_valid(pts, kma)
    if not cc_mode:
        return m
    kcc = kernel(w_cc, kind_cc or kind)
    kappa, binormal, alpha = _curvature(m)
    r = _shrink(alpha, kma)
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.where(kappa > 0, (1.0 / np.where(kappa > 0, kappa, 1.0)) * (1.0 / r - 1.0), 0.0)
    out_len = len(m) - 2 * (w_cc + 1)
    out = np.zeros((max(out_len, 0), 3))
    for j in range(out_len):
        c = j + w_cc + 1
        tangent = m[c + 1] - m[c - 1]
        norm = np.linalg.norm(tangent)
        tangent = tangent / norm if norm > 0 else tangent
        shift = np.zeros(3)
        for q in range(2 * w_cc + 1):
            ell = j + q + 1
            shift += kcc[q] * gain[ell] * binormal[ell]
        out[j] = m[c] + np.cross(tangent, shift)
    return out


def _boundary_pairs(w_ma: int, w_cc: int) -> dict[int, tuple[int, int]]:
    """Smaller (w_ma, w_cc) pairs by reach h = w_ma + w_cc + 1: decrement the larger, w_cc on ties."""
    pairs = {w_ma + w_cc + 1: (w_ma, w_cc)}
    a, b = w_ma, w_cc
    while a + b > 0:
        if a > b:
            a -= 1
        else:
            b -= 1
        pairs[a + b + 1] = (a, b)
    return pairs


def ccma(points: np.ndarray, w_ma: int = 5, w_cc: int = 3, mode: str = "fill_boundary", kind: str = "hanning",
         cc_mode: bool = True) -> np.ndarray:
    """Smooth a path [N,2|3]; returns the same length (mode "none": shorter, n - 2 w_ccma).

    Modes: "padding" repeats the end points; "wrapping" treats the path as closed; "none" is the raw
    filter; "fill_boundary" keeps the end points and gives boundary points the widest window that still
    fits (also for paths shorter than the full window).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must be [N,2] or [N,3], got {pts.shape}")
    dim = pts.shape[1]
    if dim == 2:
        pts = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
    n = len(pts)
    reach = w_ma + w_cc + 1 if cc_mode else w_ma
    if n < 3:
        return pts[:, :dim].copy()
    if mode == "padding":
        padded = np.concatenate([np.repeat(pts[:1], reach, 0), pts, np.repeat(pts[-1:], reach, 0)])
        out = ccma_core(padded, w_ma, w_cc, kind, cc_mode=cc_mode)
    elif mode == "wrapping":
        padded = np.concatenate([pts[-reach:], pts, pts[:reach]]) if reach else pts
        out = ccma_core(padded, w_ma, w_cc, kind, cc_mode=cc_mode)
    elif mode == "none":
        if n < 2 * reach + 1:
            raise ValueError(f"CCMA mode 'none' needs at least {2 * reach + 1} points, got {n}")
        out = ccma_core(pts, w_ma, w_cc, kind, cc_mode=cc_mode)
    elif mode == "fill_boundary":
        out = pts.copy()
        pairs = _boundary_pairs(w_ma, w_cc) if cc_mode else {}
        for p in range(1, n - 1):
            h = min(p, n - 1 - p, reach)
            window = pts[p - h:p + h + 1]
            if not cc_mode:
                out[p] = ccma_core(window, h, 0, kind, cc_mode=False)[0]
                continue
            a, b = pairs[h]
            if a == 0:  # too close to the end for curvature: a 3-point MA (or nothing if MA is off)
                out[p] = ccma_core(pts[p - 1:p + 2], 1, 0, kind, cc_mode=False)[0] if w_ma > 0 else pts[p]
            else:
                out[p] = ccma_core(window, a, b, kind)[0]
    else:
        raise ValueError(f"unknown CCMA mode {mode!r}")
    return out[:, :dim]


def ma_half_widths(n: int, w_ma: int, w_cc: int, mode: str = "fill_boundary") -> np.ndarray:
    """The moving-average half-width CCMA uses at each of n points (for smoothing rotations alike)."""
    if mode != "fill_boundary":
        return np.full(n, w_ma)
    pairs = _boundary_pairs(w_ma, w_cc)
    reach = w_ma + w_cc + 1
    out = np.zeros(n, dtype=int)
    for p in range(1, n - 1):
        a = pairs[min(p, n - 1 - p, reach)][0]
        out[p] = (1 if w_ma > 0 else 0) if a == 0 else a
    return out
