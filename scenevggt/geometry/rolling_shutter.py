"""Undo a rolling shutter's shear on a colour image, from the camera's angular velocity.

A rolling-shutter camera exposes row v at t + (v / (H - 1) - 1/2) * readout around the frame's stamp t (the
middle row at the stamp). Turning at w rad/s, the top and bottom rows then see the scene from orientations
w * readout apart: at 50 deg/s and a 25 ms readout that is 1.25 deg, 6 px at 320 px. Dense RGB-D alignment
pairs each pixel's colour with its depth, which a Kinect-like sensor captures without that shear, so the
colour's shear becomes a pose error shared by every frame tracked against the keyframe. The image is
resampled as a global shutter at the stamp would have seen it.

Rotation only: at hand-held speeds the rotation moves the image by several pixels during the readout, while
walking at 1 m/s moves a point 1 m away by about 3 px over the whole 25 ms, and less for farther points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_schemas.records import CameraIntrinsics

#: Fixed-point steps for the row a global-shutter pixel was read from (its time depends on that row).
_ROW_STEPS = 2
#: Below this shear (pixels between the middle and the top row) the image is left as it is.
MIN_SHEAR_PX = 0.05


@dataclass(frozen=True)
class ShutterCorrection:
    """A resampled colour image and where its pixels came from outside the recorded one."""

    rgb: np.ndarray
    outside: np.ndarray | None  # bool [H,W]: no recorded pixel (None: every pixel has one)


def shear_px(intrinsics: CameraIntrinsics, angular_velocity: np.ndarray, readout_s: float) -> float:
    """How far the top row moves against the middle row during half the readout (pixels)."""
    return float(max(intrinsics.fx, intrinsics.fy) * np.linalg.norm(angular_velocity) * readout_s / 2)


def source_pixels(intrinsics: CameraIntrinsics, angular_velocity: np.ndarray,
                  readout_s: float) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel of the global-shutter image, its (column, row) in the rolling-shutter image (float32).

    A ray x seen at the stamp is seen at time tau in the camera turned by exp(w tau), at exp(-w tau) x (small
    angles: x - tau w cross x). Its row gives tau, so the row is found by fixed-point steps, which shrink the
    error by the shear over the image height (a few pixels in hundreds) each time.
    """
    K = intrinsics
    x = ((np.arange(K.width, dtype=np.float32) - np.float32(K.cx)) / np.float32(K.fx))[None, :]
    y = ((np.arange(K.height, dtype=np.float32) - np.float32(K.cy)) / np.float32(K.fy))[:, None]
    wx, wy, wz = (np.float32(c) for c in np.asarray(angular_velocity, dtype=np.float64))
    scale = np.float32(readout_s / max(1, K.height - 1))
    tau = (np.arange(K.height, dtype=np.float32) * scale - np.float32(readout_s / 2))[:, None]
    for _ in range(_ROW_STEPS):
        sz = 1 - tau * (wx * y - wy * x)
        su = (x - tau * (wy - wz * y)) / sz * np.float32(K.fx) + np.float32(K.cx)
        sv = (y - tau * (wz * x - wx)) / sz * np.float32(K.fy) + np.float32(K.cy)
        tau = sv * scale - np.float32(readout_s / 2)
    return su.astype(np.float32, copy=False), sv.astype(np.float32, copy=False)


def global_shutter_colour(rgb: np.ndarray, intrinsics: CameraIntrinsics, angular_velocity: np.ndarray,
                          readout_s: float) -> ShutterCorrection:
    """The colour image a global shutter at the stamp would have recorded (bilinear resampling)."""
    import cv2

    if readout_s <= 0 or shear_px(intrinsics, angular_velocity, readout_s) < MIN_SHEAR_PX:
        return ShutterCorrection(rgb, None)
    su, sv = source_pixels(intrinsics, angular_velocity, readout_s)
    out = cv2.remap(rgb, su, sv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    outside = (su < 0) | (su > intrinsics.width - 1) | (sv < 0) | (sv > intrinsics.height - 1)
    return ShutterCorrection(out, outside if outside.any() else None)
