"""The colour camera of the Kinect-like sensor model: rolling shutter, auto-exposure, motion blur, noise.

- Rolling shutter: row v is exposed at t + (v / (H - 1) - 1/2) * READOUT_S around the frame's stamp t
  (the middle row is exposed at the stamp, where the ground-truth pose is given); each row is ray-cast
  from the camera pose of its own instant, so fast motion shears and bends straight lines.
- Auto-exposure: a meter renders the scene at METER_SIZE and measures its mean luminance L (0..1); the
  camera wants an image of mean AE_TARGET, so its target gain is AE_TARGET / L, clipped to GAIN_RANGE.
  The applied gain a follows the target with a first-order lag of time constant AE_TAU_S (a real AE
  reacts within a few frames, so brightness over- and undershoots after a turn). Exposure time is
  EXPOSURE_S * a, clipped to EXPOSURE_RANGE_S (a darker view first gets a longer exposure); the rest of
  a is analogue gain. The image is the ideal render times a.
- Motion blur: during the exposure e the image moves by the rotation's flow; at the image centre that
  is f * e * (w_y, -w_x) pixels for camera angular velocity w (rad/s). The frame is convolved with a
  line kernel of that length and direction (one kernel per frame: the spatial variation from roll and
  from translation parallax is left out; at hand-held speeds rotation dominates).
- Noise: Gaussian read noise of IMAGE_NOISE grey levels, amplified by the analogue gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

READOUT_S = 0.025
METER_SIZE = (40, 30)
AE_TARGET = 0.42
AE_TAU_S = 0.20
GAIN_RANGE = (0.5, 3.0)
EXPOSURE_S = 0.010
EXPOSURE_RANGE_S = (0.004, 0.020)
IMAGE_NOISE = 1.5
MIN_BLUR_PX = 0.5  # below this no kernel is applied


@dataclass(frozen=True)
class Exposure:
    """What the colour camera did for one frame (for tests and the recording's notes)."""

    gain: float  # total brightness factor applied to the ideal render
    exposure_s: float
    analogue_gain: float
    blur_px: tuple[float, float]  # image motion (du, dv) during the exposure


def row_times_s(height: int) -> np.ndarray:
    """Offset of each row's exposure from the frame stamp, in seconds."""
    return (np.arange(height) / max(1, height - 1) - 0.5) * READOUT_S


def luminance(rgb: np.ndarray) -> float:
    return float((rgb.astype(np.float32) @ np.array([0.299, 0.587, 0.114], dtype=np.float32)).mean() / 255)


def lagged_gains(luminances: list[float], fps: int) -> list[float]:
    """The applied AE gain per frame, from each frame's metered luminance (first frame starts settled)."""
    alpha = 1 - math.exp(-1 / (fps * AE_TAU_S))
    out, gain = [], None
    for lum in luminances:
        target = float(np.clip(AE_TARGET / max(lum, 1e-3), *GAIN_RANGE))
        gain = target if gain is None else gain + alpha * (target - gain)
        out.append(gain)
    return out


def exposure_for(gain: float, angular_velocity: np.ndarray, focal_px: float) -> Exposure:
    exposure = float(np.clip(EXPOSURE_S * gain, *EXPOSURE_RANGE_S))
    w = angular_velocity
    blur = (focal_px * exposure * float(w[1]), -focal_px * exposure * float(w[0]))
    return Exposure(gain, exposure, gain * EXPOSURE_S / exposure, blur)


def blur_kernel(du: float, dv: float) -> np.ndarray | None:
    """A normalised line kernel of length |(du, dv)| pixels (sub-pixel, bilinear splats); None if tiny."""
    length = math.hypot(du, dv)
    if length < MIN_BLUR_PX:
        return None
    half = int(math.ceil(length / 2)) + 1
    k = np.zeros((2 * half + 1, 2 * half + 1), dtype=np.float32)
    n = max(2, int(math.ceil(length * 4)))
    for s in np.linspace(-0.5, 0.5, n):
        x, y = half + s * du, half + s * dv
        x0, y0 = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - x0, y - y0
        k[y0, x0] += (1 - fx) * (1 - fy)
        k[y0, x0 + 1] += fx * (1 - fy)
        k[y0 + 1, x0] += (1 - fx) * fy
        k[y0 + 1, x0 + 1] += fx * fy
    return k / k.sum()


def expose(rgb: np.ndarray, exposure: Exposure, rng: np.random.Generator) -> np.ndarray:
    """Blur, gain, read noise, 8-bit quantisation of an ideal render."""
    img = rgb.astype(np.float32)
    kernel = blur_kernel(*exposure.blur_px)
    if kernel is not None:
        img = cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REFLECT)
    img *= np.float32(exposure.gain)
    img += (IMAGE_NOISE * exposure.analogue_gain) * rng.standard_normal(img.shape, dtype=np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
