"""The hybrid RGB-D odometry's Gauss-Newton levels with bilinear sampling, so the pose converges below a pixel.

Open3D's one-iteration kernel looks the target up at the nearest pixel (`roundf` of the projection). Its residuals
are then flat between pixel centres and jump at their edges, so Gauss-Newton wanders by a fraction of a pixel
instead of converging: on the built-in scene with an ideal sensor at 320x240 (depth edges dropped, as the tracker
drops them), consecutive frames registered 5.6 mm and 0.115 deg off the truth (medians), against 0.33 mm and
0.005 deg with the same terms sampled bilinearly (tests/test_subpixel_odometry.py). A lookup across a depth edge
mixes two surfaces: without the tracker's edge rejection the same pairs land about 1.7 mm off. On the coarser
levels the same wandering kept Open3D's kernel from ever stopping early; sampled bilinearly, each stops once its
steps are small (`odometry_pyramid.COARSE_TOLERANCE_PX`).

The terms are Open3D's hybrid ones: photometric (grey level) and geometric (target depth against the moved source
depth), each weighted 0.5, with Huber weights (iteratively reweighted) on both and the depth outlier cut-off; the
step is a left-multiplied twist (rotation, translation). The target's gradients are Sobel / 8; the source is every
other valid pixel (a checkerboard: half the work, and on the ideal scene the same accuracy as all of them) as 3D
points. The Gauss-Newton loop itself is compiled (`hybrid_kernel`): bilinear samples with exact weights, float64
sums in point order; the same inputs give the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Open3D's weights of the photometric and the depth term (sqrt 0.5 on each residual).
_LAMBDA = 0.5


@dataclass(frozen=True)
class SourcePoints:
    """A source level's valid pixels as camera points (3 x n) and their grey."""

    xyz: np.ndarray  # (3, n) float32
    grey: np.ndarray  # (n,) float32
    typical_z: float  # mean depth, to turn a step's translation into pixels
    pixels: int  # the level's pixel count (Open3D's fitness is inliers over all pixels)


@dataclass(frozen=True)
class TargetMaps:
    """A target level's grey, depth and their gradients, for bilinear lookups: two 4-channel images."""

    grey_gradients_depth: np.ndarray  # (rows, cols, 4): grey, d grey/du, d grey/dv, depth (0 invalid)
    depth_gradients_valid: np.ndarray  # (rows, cols, 4): d depth/du, d depth/dv, 1 where depth and both gradients are valid, 0


def source_points(depth: np.ndarray, grey: np.ndarray, K: np.ndarray) -> SourcePoints:
    """From a pyramid level's float32 depth (NaN invalid), grey and intrinsics."""
    rows, cols = depth.shape
    keep = np.isfinite(depth)
    keep[0::2, 1::2] = False  # every other pixel, as a checkerboard: half the work, the same image support
    keep[1::2, 0::2] = False
    v, u = np.nonzero(keep)
    z = depth[v, u].astype(np.float32)
    xyz = np.empty((3, len(v)), np.float32)
    xyz[0] = (u.astype(np.float32) - np.float32(K[0, 2])) / np.float32(K[0, 0]) * z
    xyz[1] = (v.astype(np.float32) - np.float32(K[1, 2])) / np.float32(K[1, 1]) * z
    xyz[2] = z
    g = np.ascontiguousarray(grey[v, u], dtype=np.float32)
    return SourcePoints(xyz, g, float(z.mean()) if len(v) else 1.0, (rows * cols + 1) // 2)


def target_maps(depth: np.ndarray, grey: np.ndarray) -> TargetMaps:
    """From a pyramid level's float32 depth (NaN invalid, as `odometry_pyramid` clips it) and grey."""
    import cv2

    def gradients(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
        dy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
        return dx, dy

    gx, gy = gradients(grey)
    dx, dy = gradients(depth)  # NaN spreads to the neighbours of a hole
    valid = np.isfinite(depth) & np.isfinite(dx) & np.isfinite(dy)
    zero = np.float32(0)
    first = np.dstack([grey, gx, gy, np.where(valid, depth, zero)]).astype(np.float32)
    second = np.dstack([np.where(valid, dx, zero), np.where(valid, dy, zero), valid.astype(np.float32),
                        np.zeros_like(depth)]).astype(np.float32)
    return TargetMaps(np.ascontiguousarray(first), np.ascontiguousarray(second))


def refine_hybrid(source: SourcePoints, target: TargetMaps, K: np.ndarray, T: np.ndarray, max_iterations: int,
                  depth_outlier_trunc: float, depth_huber_delta: float, intensity_huber_delta: float,
                  tolerance_px: float = 0.01) -> tuple[np.ndarray, float, int]:
    """Gauss-Newton from `T` (source camera to target camera), compiled (`hybrid_kernel.refine`): the refined T,
    Open3D's fitness (inliers over all pixels) at the last linearisation, and the iterations it ran. Stops early
    when a step moves the image by less than `tolerance_px`. Raises RuntimeError where the system is singular (too
    few inliers), as Open3D does."""
    from . import hybrid_kernel  # Numba only where the odometry runs

    T, fitness, iterations, status = hybrid_kernel.refine(
        source.xyz, source.grey, target.grey_gradients_depth, target.depth_gradients_valid,
        float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), np.array(T, dtype=np.float64),
        int(max_iterations), float(depth_outlier_trunc), float(depth_huber_delta), float(intensity_huber_delta),
        float(np.sqrt(_LAMBDA)), float(source.typical_z), float(tolerance_px), int(source.pixels))
    if status == hybrid_kernel.TOO_FEW_INLIERS:
        raise RuntimeError("too few inliers for the odometry's linear system")
    if status == hybrid_kernel.SINGULAR:
        raise RuntimeError("singular odometry system")
    return T, float(fitness), int(iterations)
