"""Kinect-like structured-light depth: disparity noise and quantisation, and the holes such a sensor leaves.

A structured-light sensor measures disparity d = f b / z (f: IR focal length in pixels, b: projector-
camera baseline), so errors made in disparity grow with z^2 in depth (Khoshelham and Elberink 2012
report about this rate for the Kinect v1). The model, applied to the ideal z-depth of the depth frame
(already rendered at the depth frame's own time and pose):

- noise: d' = d + N(0, DISPARITY_NOISE_PX^2), per pixel, so sigma_z(z) ~ z^2 * DISPARITY_NOISE_PX / (f b)
  = 1.6 mm at 1 m, 6.4 mm at 2 m, 2.6 cm at 4 m;
- quantisation: d' is rounded to DISPARITY_STEP_PX (1/8 pixel, the Kinect's sub-pixel resolution), so
  depth takes discrete values with steps dz(z) = z^2 * DISPARITY_STEP_PX / (f b) = 2.9 mm at 1 m, 4.6 cm
  at 4 m;
- range: nothing nearer than MIN_RANGE_M or farther than MAX_RANGE_M (0.5-4.5 m), true or measured;
- far surfaces: beyond FAR_FADE_START_M a pixel is lost with a probability that rises linearly to
  FAR_LOSS_AT_MAX at MAX_RANGE_M (the projected pattern fades);
- depth edges: pixels within EDGE_HOLE_PX (at 640 px width, scaled with the image) of a depth jump of
  more than EDGE_JUMP_REL (relative) are lost (mixed pixels and the projector's occlusion shadow);
- dark surfaces: a surface whose reflectance (material albedo times shading, 0..1) is below DARK_START
  is lost with a probability rising linearly to DARK_LOSS_MAX at DARK_FULL (too little IR comes back);
- speckle: SPECKLE_LOSS of the remaining pixels are lost at random.
f and b are the sensor's (KINECT_FOCAL_PX at 640 px width, KINECT_BASELINE_M), fixed whatever the
output resolution, so the noise in metres does not depend on the image size. All draws come from the
frame's own seeded generator: any frame can be regenerated alone.
"""

from __future__ import annotations

import cv2
import numpy as np

from .sensors import EDGE_JUMP_REL, depth_edges

KINECT_FOCAL_PX = 580.0  # IR camera focal length at 640x480
KINECT_BASELINE_M = 0.075  # projector - IR camera
DISPARITY_NOISE_PX = 0.07
DISPARITY_STEP_PX = 1.0 / 8.0
MIN_RANGE_M = 0.5
MAX_RANGE_M = 4.5
FAR_FADE_START_M = 3.5
FAR_LOSS_AT_MAX = 0.5
EDGE_HOLE_PX = 2.0
DARK_START = 0.16
DARK_FULL = 0.06
DARK_LOSS_MAX = 0.95
SPECKLE_LOSS = 0.002
FB = KINECT_FOCAL_PX * KINECT_BASELINE_M  # pixel metres

__all__ = ["EDGE_JUMP_REL", "kinect_depth", "noise_sigma_m", "quantisation_step_m"]


def noise_sigma_m(z: np.ndarray | float) -> np.ndarray | float:
    """Standard deviation of the disparity noise, in metres of depth, at depth z (before quantisation)."""
    return np.square(z) * DISPARITY_NOISE_PX / FB


def quantisation_step_m(z: np.ndarray | float) -> np.ndarray | float:
    """Spacing of the depth values the sensor can output near depth z."""
    return np.square(z) * DISPARITY_STEP_PX / FB


def _edge_band(depth: np.ndarray) -> np.ndarray:
    radius = max(1, int(round(EDGE_HOLE_PX * depth.shape[1] / 640)))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius - 1, 2 * radius - 1))
    return cv2.dilate(depth_edges(depth).astype(np.uint8), kernel).astype(bool)


def kinect_depth(depth: np.ndarray, reflectance: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The depth a Kinect would report for the ideal z-depth `depth` (NaN = no surface): NaN where lost."""
    z = depth.astype(np.float32)
    valid = np.isfinite(z) & (z >= MIN_RANGE_M) & (z <= MAX_RANGE_M)
    with np.errstate(divide="ignore", invalid="ignore"):
        disparity = np.float32(FB) / z
    disparity += np.float32(DISPARITY_NOISE_PX) * rng.standard_normal(z.shape, dtype=np.float32)
    step = np.float32(DISPARITY_STEP_PX)
    disparity = np.rint(disparity / step) * step
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.float32(FB) / disparity
    draw = rng.random(z.shape, dtype=np.float32)
    far = np.clip((z - FAR_FADE_START_M) / (MAX_RANGE_M - FAR_FADE_START_M), 0, 1) * FAR_LOSS_AT_MAX
    dark = np.clip((DARK_START - reflectance) / (DARK_START - DARK_FULL), 0, 1) * DARK_LOSS_MAX
    p_lost = 1 - (1 - np.nan_to_num(far)) * (1 - dark) * (1 - SPECKLE_LOSS)
    lost = ~valid | (draw < p_lost) | _edge_band(depth) | ~((out >= MIN_RANGE_M) & (out <= MAX_RANGE_M))
    out[lost] = np.nan
    return out.astype(np.float32)
