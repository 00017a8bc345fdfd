"""Pinhole camera maths, written once: pixels and depth to points, points to pixels, and the depth test.

Why one module: the map, 3D lifting, the object memory's visibility, the oracle tracker, the reconstruction
ground truth and the scorer all project and unproject. Each used to carry its own copy, with its own rules
for points behind the camera, missing depth and the occlusion tolerance. Here those rules are parameters
with names (`DepthTest`, `DepthTolerance`, `InvalidDepth`, `min_depth`), so a caller says which it wants.

Conventions (data_schemas.records): OpenCV axes (x right, y down, z forward), `T_world_camera` is
camera-to-world, a pixel's integer coordinates are its centre, depth is metres along z and NaN marks a
pixel with no measurement (a depth of 0 is a number to the depth test; callers turn 0 into NaN first,
or select pixels with `valid_depth`).

The arithmetic is broadcast per axis, not a BLAS matmul: BLAS thread pools oversubscribe a busy machine
on these thin [N,3] x [3,3] products, and one formula everywhere keeps every caller's bits the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from .records import CameraIntrinsics


class DepthTest(Enum):
    """How a projected point is compared with the depth the camera observed at its pixel."""

    NONE = "none"  # no test: every point in front of the camera and inside the image is visible
    NOT_BEHIND = "not_behind"  # one-sided: z <= z_obs + tolerance (nearer than the surface is fine)
    ON_SURFACE = "on_surface"  # two-sided: |z_obs - z| <= tolerance (the point is the surface seen)


class InvalidDepth(Enum):
    """What a pixel without a depth measurement (NaN) says about a point projected onto it (an infinite
    depth is a measurement: a surface at infinity, which nothing is behind)."""

    HIDDEN = "hidden"  # cannot confirm the point: not visible
    VISIBLE = "visible"  # nothing observed in front of it: visible


@dataclass(frozen=True)
class DepthTolerance:
    """Occlusion tolerance `base_m + per_m * z` in metres: depth noise and the depth error a pose error
    causes both grow with distance, so a fixed tolerance calls a far point occluded by its own surface."""

    base_m: float = 0.0
    per_m: float = 0.0


@dataclass(frozen=True)
class Projection:
    """Points [N] projected into one camera (pixel coordinates of every point, masks of which count)."""

    u: np.ndarray  # float64 pixel columns (points behind the camera are divided by `min_depth`: meaningless)
    v: np.ndarray  # float64 pixel rows
    z: np.ndarray  # float64 depth along the camera axis
    ui: np.ndarray  # int64 nearest pixel column
    vi: np.ndarray  # int64 nearest pixel row
    inside: np.ndarray  # bool: in front of the camera (z > min_depth) and its nearest pixel in the image
    visible: np.ndarray  # bool: inside and passing the depth test (equal to `inside` without a depth test)


def valid_depth(depth: np.ndarray, max_depth: float = np.inf) -> np.ndarray:
    """Pixels with a usable measurement: finite, positive, at most `max_depth` metres."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (depth > 0) & (depth <= max_depth)


def depth_pixels(depth: np.ndarray, *, stride: int = 1, max_depth: float = np.inf,
                 mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns u, rows v (int64, full resolution) and depths z (float64) of every `stride`-th pixel with a
    valid depth (and inside `mask`, when given), in row-major order."""
    d = depth[::stride, ::stride]
    keep = valid_depth(d, max_depth)
    if mask is not None:
        keep &= mask[::stride, ::stride]
    v, u = np.nonzero(keep)
    return u * stride, v * stride, d[v, u].astype(np.float64)


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """`T` (4x4) applied to points [N,3]: float64 [N,3]."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    R, t = T[:3, :3], T[:3, 3]
    out = np.empty((len(p), 3), np.float64)
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    for axis in range(3):
        out[:, axis] = R[axis, 0] * x + R[axis, 1] * y + R[axis, 2] * z + t[axis]
    return out


def unproject(u: np.ndarray, v: np.ndarray, z: np.ndarray, intrinsics: CameraIntrinsics,
              T_world_camera: np.ndarray | None = None) -> np.ndarray:
    """Pixels (u, v) at depths z to points float64 [N,3]: camera frame, or world frame given `T_world_camera`.

    The inverse of `project` for points in front of the camera: `project(unproject(u, v, z)).u == u`."""
    z = np.asarray(z, dtype=np.float64)
    x = (np.asarray(u) - intrinsics.cx) / intrinsics.fx * z
    y = (np.asarray(v) - intrinsics.cy) / intrinsics.fy * z
    cam = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    return cam if T_world_camera is None else transform_points(T_world_camera, cam)


def pixel_rays(intrinsics: CameraIntrinsics) -> np.ndarray:
    """Camera-frame ray directions float64 [H*W, 3] with z = 1, row-major over the image."""
    u, v = np.meshgrid(np.arange(intrinsics.width, dtype=np.float64), np.arange(intrinsics.height, dtype=np.float64))
    return unproject(u.ravel(), v.ravel(), np.ones(u.size), intrinsics)


def project(points: np.ndarray, intrinsics: CameraIntrinsics, T_world_camera: np.ndarray | None = None,
            depth: np.ndarray | None = None, depth_test: DepthTest = DepthTest.NONE,
            tolerance: DepthTolerance = DepthTolerance(), invalid_depth: InvalidDepth = InvalidDepth.HIDDEN,
            min_depth: float = 1e-6) -> Projection:
    """Project points [N,3] (world frame given `T_world_camera`, else camera frame) into the image.

    A point counts as inside when z > `min_depth` and its nearest pixel lies in the image (the depth map's
    size when `depth` is given, else the intrinsics'). With `depth` and a `depth_test`, an inside point is
    visible when it passes the test against the depth observed at its pixel; pixels without a measurement
    decide by `invalid_depth`.
    """
    if depth_test is not DepthTest.NONE and depth is None:
        raise ValueError(f"depth test {depth_test.value!r} needs the observed depth map")
    cam = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if T_world_camera is not None:
        cam = transform_points(np.linalg.inv(T_world_camera), cam)
    z = cam[:, 2]
    front = z > min_depth
    zs = np.where(front, z, min_depth)
    u = intrinsics.fx * cam[:, 0] / zs + intrinsics.cx
    v = intrinsics.fy * cam[:, 1] / zs + intrinsics.cy
    h, w = depth.shape[:2] if depth is not None else (intrinsics.height, intrinsics.width)
    with np.errstate(invalid="ignore"):
        ui, vi = np.round(u).astype(np.int64), np.round(v).astype(np.int64)
    inside = front & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    visible = inside.copy()
    if depth is not None and depth_test is not DepthTest.NONE:
        z_in = z[inside]
        z_obs = depth[vi[inside], ui[inside]].astype(np.float64)
        passed = depth_test_passes(z_in, z_obs, depth_test, tolerance, invalid_depth)
        visible[inside] = passed
    return Projection(u, v, z, ui, vi, inside, visible)


def depth_or_zero(depth: np.ndarray) -> np.ndarray:
    """Depth as float32 with every invalid pixel (NaN, negative) at 0: what OpenCV and Open3D take as "no depth".
    `np.fmax` rather than `np.nan_to_num`, which costs 25x as much on a 320x240 image."""
    return np.fmax(np.asarray(depth, dtype=np.float32), np.float32(0))


def reproject_depth(depth: np.ndarray, intrinsics: CameraIntrinsics, T_target_source: np.ndarray) -> np.ndarray:
    """A depth map [H,W] (metres, NaN/0 invalid) seen by the same camera at another pose (`T_target_source`
    maps the source camera's points into the target camera), z-buffered: the nearest surface wins; NaN where
    nothing lands.

    `unproject` then `project`, in float32 on the whole pixel grid with K folded into the motion and the
    invalid pixels masked at the end (it agrees with them to float32 rounding): depth re-timing runs it twice
    for nearly every frame of a real recording, and in float64 on the gathered valid pixels it cost 2.4x as much.
    """
    h, w = depth.shape
    K = intrinsics
    xn = ((np.arange(w, dtype=np.float32) - np.float32(K.cx)) / np.float32(K.fx))[None, :]
    yn = ((np.arange(h, dtype=np.float32) - np.float32(K.cy)) / np.float32(K.fy))[:, None]
    z = depth_or_zero(depth)  # no NaN arithmetic below
    A = (K.K @ T_target_source[:3, :3]).astype(np.float32)  # K R: the moved point's pixel coordinates times z
    b = (K.K @ T_target_source[:3, 3]).astype(np.float32)
    zt = (A[2, 0] * xn + A[2, 1] * yn + A[2, 2]) * z + b[2]
    seen = (z > 0) & (zt > 1e-6)
    inverse = np.float32(1) / np.where(seen, zt, np.float32(1))
    u = np.rint(((A[0, 0] * xn + A[0, 1] * yn + A[0, 2]) * z + b[0]) * inverse)
    v = np.rint(((A[1, 0] * xn + A[1, 1] * yn + A[1, 2]) * z + b[1]) * inverse)
    seen &= (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    pixel = np.where(seen, v.astype(np.float64) * w + u, 0.0).astype(np.int64)
    out = np.full(h * w, np.inf, np.float32)
    np.minimum.at(out, pixel.ravel(), np.where(seen, zt, np.float32(np.inf)).ravel())  # nearest wins
    out[np.isinf(out)] = np.nan
    return out.reshape(h, w)


def depth_test_passes(z: np.ndarray, z_obs: np.ndarray, depth_test: DepthTest, tolerance: DepthTolerance,
                      invalid_depth: InvalidDepth = InvalidDepth.HIDDEN) -> np.ndarray:
    """Per point: does depth `z` agree with the observed `z_obs` under the test (see `DepthTest`)?"""
    z, z_obs = np.asarray(z, dtype=np.float64), np.asarray(z_obs, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        if depth_test is DepthTest.NONE:
            passed = np.ones(z.shape, dtype=bool)
        elif depth_test is DepthTest.NOT_BEHIND:
            passed = z <= z_obs + tolerance.base_m + tolerance.per_m * z
        elif depth_test is DepthTest.ON_SURFACE:
            passed = np.abs(z_obs - z) <= tolerance.base_m + tolerance.per_m * z
        else:
            raise ValueError(f"unknown depth test {depth_test!r}")
    return np.where(np.isnan(z_obs), invalid_depth is InvalidDepth.VISIBLE, passed)
