"""Frames as an ideal pinhole camera would have recorded them: lens distortion removed, K kept.

Every consumer of a frame (the tracker, the segmenter, the map, the track head) projects with fx, fy, cx, cy
alone. A recording keeps its camera's raw images and distortion coefficients (the MCAP contract: the log is
what the sensor gave), so the frames are undistorted once, when they are read for the pipeline. TUM's fr1
Kinect, for one, has k1 0.26, k2 -0.95, k3 1.16: pixels move by 2.6 % of their radius at the left and right
edges, 8 px at 640 px, and by 26 px in the corners.

Each image is undistorted with its own camera's model: a depth image registered 1:1 to the colour image
carries the colour camera's intrinsics, distortion included, and so gets the same resampling. Colour is
interpolated bilinearly; depth, confidence and instance ids are sampled nearest (no blending across edges).
Pixels that see past the raw image's border get no depth, no confidence and no instance; their colour is the
nearest border colour, so that no false edge appears there.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np

from .records import CameraIntrinsics, Frame


def is_distorted(intrinsics: CameraIntrinsics | None) -> bool:
    return intrinsics is not None and any(float(d) != 0.0 for d in intrinsics.distortion)


def pinhole(intrinsics: CameraIntrinsics) -> CameraIntrinsics:
    """The same camera without distortion (what an undistorted image is)."""
    return dataclasses.replace(intrinsics, distortion=(0.0,) * len(intrinsics.distortion))


@lru_cache(maxsize=8)
def _maps(intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    import cv2

    K = np.asarray(intrinsics.K, dtype=np.float64)
    D = np.asarray(intrinsics.distortion, dtype=np.float64)
    size = (intrinsics.width, intrinsics.height)
    if intrinsics.distortion_model in ("plumb_bob", "rational_polynomial"):
        map_x, map_y = cv2.initUndistortRectifyMap(K, D, None, K, size, cv2.CV_32FC1)
    elif intrinsics.distortion_model == "equidistant" and len(D) == 4:  # fisheye (RealSense kannala_brandt4)
        map_x, map_y = cv2.fisheye.initUndistortRectifyMap(K, D, np.eye(3), K, size, cv2.CV_32FC1)
    else:
        raise ValueError(f"distortion model {intrinsics.distortion_model!r} with {len(D)} coefficients is not "
                         f"supported (plumb_bob, rational_polynomial, equidistant with 4)")
    map_x.setflags(write=False)
    map_y.setflags(write=False)
    return map_x, map_y


def undistort_image(image: np.ndarray, intrinsics: CameraIntrinsics, nearest: bool = False,
                    fill: float = 0.0) -> np.ndarray:
    """One image (H x W or H x W x C, at the intrinsics' size) resampled as the pinhole camera sees it."""
    import cv2

    if not is_distorted(intrinsics):
        return image
    if image.shape[:2] != (intrinsics.height, intrinsics.width):
        raise ValueError(f"a {image.shape[1]}x{image.shape[0]} image cannot be undistorted with intrinsics for "
                         f"{intrinsics.width}x{intrinsics.height}")
    map_x, map_y = _maps(intrinsics)
    if nearest:
        return cv2.remap(image, map_x, map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=fill)
    return cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def undistort_frame(frame: Frame) -> Frame:
    """The frame with every image undistorted by its own camera, and intrinsics without distortion.

    A frame whose cameras have no distortion is returned as it is (the same object).
    """
    colour, depth_camera = frame.intrinsics, frame.depth_intrinsics
    if not is_distorted(colour) and not is_distorted(depth_camera):
        return frame
    changes: dict = {}
    if is_distorted(colour):
        changes["rgb"] = undistort_image(frame.rgb, colour)
        changes["intrinsics"] = pinhole(colour)
        if frame.instance_ids is not None:  # segmented on the colour image
            changes["instance_ids"] = undistort_image(frame.instance_ids, colour, nearest=True, fill=0)
    if depth_camera is not None and is_distorted(depth_camera):
        if frame.depth is not None:
            changes["depth"] = undistort_image(frame.depth, depth_camera, nearest=True, fill=float("nan"))
        if frame.depth_confidence is not None:
            changes["depth_confidence"] = undistort_image(frame.depth_confidence, depth_camera, nearest=True, fill=0)
        changes["depth_intrinsics"] = pinhole(depth_camera)
    return dataclasses.replace(frame, **changes)
