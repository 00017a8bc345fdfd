"""Sensor depth on the colour grid: phone LiDAR and some RGB-D devices store depth at their own size."""

from __future__ import annotations

import numpy as np

from data_schemas.camera import depth_or_zero
from data_schemas.records import CameraIntrinsics, Frame


def _depth_camera(frame: Frame, shape: tuple[int, int]) -> CameraIntrinsics:
    Kd = frame.depth_intrinsics or frame.intrinsics
    if (Kd.width, Kd.height) != (shape[1], shape[0]):
        Kd = Kd.scaled(shape[1], shape[0])
    return Kd


def on_colour_grid(image: np.ndarray, frame: Frame, fill: float = float("nan")) -> np.ndarray:
    """Resample a depth-camera image (depth, device confidence) to the colour intrinsics, nearest.

    Assumes the depth camera shares the colour camera's centre (registered depth), so a colour pixel
    maps through K_depth K_colour^-1; nearest sampling keeps depth edges sharp.
    """
    import cv2

    K = frame.intrinsics
    Kd = _depth_camera(frame, image.shape[:2])
    if image.shape[:2] == (K.height, K.width) and np.allclose(Kd.K, K.K):
        return image
    u = (np.arange(K.width, dtype=np.float32) - K.cx) / K.fx * Kd.fx + Kd.cx
    v = (np.arange(K.height, dtype=np.float32) - K.cy) / K.fy * Kd.fy + Kd.cy
    map_x, map_y = np.meshgrid(u, v)
    return cv2.remap(image, map_x, map_y, interpolation=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=fill)


def depth_on_colour_grid(frame: Frame) -> np.ndarray | None:
    """float32 [H,W] metres at the colour intrinsics (NaN invalid), or None when the frame has no depth."""
    if frame.depth is None:
        return None
    depth = np.asarray(frame.depth, dtype=np.float32)
    depth = np.where(depth > 0, depth, np.nan).astype(np.float32, copy=False)
    return on_colour_grid(depth, frame)


def depth_at_colour(frame: Frame) -> np.ndarray:
    """The frame's depth resized to the colour resolution (nearest; NaN and 0 stay invalid); all NaN for a
    colour frame without depth (a realistic sensor drops some).

    A plain resize, not `on_colour_grid`'s remap through both intrinsics: ground-truth scoring and the oracle
    geometry (scenevggt.testing) read rendered depth that is already registered to the colour image.
    """
    import cv2

    h, w = frame.rgb.shape[:2]
    if frame.depth is None:
        return np.full((h, w), np.nan, np.float32)
    d: np.ndarray = frame.depth.astype(np.float32)
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan).astype(np.float32)
    if d.shape != (h, w):
        d = cv2.resize(d, (w, h), interpolation=cv2.INTER_NEAREST)
    return d


def device_confidence_on_colour_grid(frame: Frame) -> np.ndarray | None:
    if frame.depth_confidence is None or frame.depth is None:
        return None
    conf = np.asarray(frame.depth_confidence, dtype=np.float32)
    if conf.shape != np.asarray(frame.depth).shape:
        return None
    return on_colour_grid(conf, frame, fill=0.0)


def depth_confidence(depth: np.ndarray, device_confidence: np.ndarray | None = None) -> np.ndarray:
    """A VGGT-like confidence (floor 1.0 = unusable) for sensor depth.

    Valid depth scores 1 + 1/(0.1 + z^2) (structured-light / ToF noise grows ~z^2); pixels at depth
    discontinuities (mixed pixels) and invalid pixels score 1.0. A device confidence (ARKit 0..2)
    scales the excess.
    """
    import cv2

    z = depth_or_zero(depth)
    grad = np.abs(cv2.Sobel(z, cv2.CV_32F, 1, 0, ksize=3))
    np.maximum(grad, np.abs(cv2.Sobel(z, cv2.CV_32F, 0, 1, ksize=3)), out=grad)
    usable = (z > 0) & ~(grad > np.float32(0.4) * np.maximum(z, np.float32(1e-3)))  # edge: > ~5% jump per pixel
    excess = 1.0 / (0.1 + z * z)
    if device_confidence is not None and device_confidence.shape == z.shape:
        excess = excess * (np.asarray(device_confidence, np.float32) / max(float(device_confidence.max()), 1.0))
    conf = np.where(usable, 1.0 + excess, 1.0)
    return conf.astype(np.float32, copy=False)
