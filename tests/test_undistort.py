"""Undistortion: raw images of a distorted camera resampled as its pinhole camera sees them."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from data_schemas.undistort import is_distorted, pinhole, undistort_frame, undistort_image

FR1 = CameraIntrinsics(640, 480, 517.3, 516.5, 318.6, 255.3, "plumb_bob", (0.2624, -0.9531, -0.0054, 0.0026, 1.1633))


def pinhole_pattern(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A smooth picture defined on pinhole pixel coordinates."""
    return 128 + 60 * np.sin(u / 23.0) * np.cos(v / 17.0) + 0.1 * (u - 320)


def raw_image(camera: CameraIntrinsics) -> np.ndarray:
    """What the distorted camera records of `pinhole_pattern`: each raw pixel shows the pinhole point it sees."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
    pts = np.stack([u.ravel(), v.ravel()], axis=1)[:, None, :]
    seen = cv2.undistortPoints(pts, camera.K, np.array(camera.distortion), P=camera.K).reshape(camera.height,
                                                                                               camera.width, 2)
    return pinhole_pattern(seen[..., 0], seen[..., 1]).astype(np.float32)


def test_a_raw_image_comes_back_as_the_pinhole_image():
    raw = raw_image(FR1)
    v, u = np.mgrid[0:480, 0:640].astype(np.float64)
    truth = pinhole_pattern(u, v)
    out = undistort_image(raw, FR1)
    inner = (slice(40, -40), slice(40, -40))
    before = np.abs(raw - truth)[inner].mean()
    after = np.abs(out - truth)[inner].mean()
    assert before > 3 and after < 0.1, (before, after)  # the distortion moves the pattern; undone, it is back


def test_depth_registered_to_colour_gets_the_same_resampling_and_no_depth_past_the_border():
    raw = raw_image(FR1)
    depth = (1.0 + raw / 100).astype(np.float32)
    ids = (raw > 150).astype(np.uint16) * 7
    frame = Frame(0, 0, np.repeat(raw.astype(np.uint8)[..., None], 3, axis=2), FR1, depth=depth,
                  depth_intrinsics=FR1, depth_confidence=np.full((480, 640), 200, np.uint8), instance_ids=ids)
    out = undistort_frame(frame)
    assert out.intrinsics == pinhole(FR1) and out.depth_intrinsics == pinhole(FR1)
    assert not is_distorted(out.intrinsics) and (out.intrinsics.fx, out.intrinsics.cy) == (FR1.fx, FR1.cy)
    grey = undistort_image(raw, FR1, nearest=True, fill=np.nan)
    np.testing.assert_array_equal(np.isnan(out.depth), np.isnan(grey))
    ok = np.isfinite(grey)
    np.testing.assert_allclose(out.depth[ok], 1.0 + grey[ok] / 100, rtol=1e-6)
    # fr1's corners look past the raw image: no depth, no confidence and no instance there
    assert np.isnan(out.depth[0, 0]) and out.depth_confidence[0, 0] == 0 and np.isfinite(out.depth[240, 320])
    assert set(np.unique(out.instance_ids)) <= {0, 7}
    assert out.rgb.dtype == np.uint8 and out.rgb[0, 0].any()  # colour keeps the border's value (no false edge)


def test_a_pinhole_frame_is_left_alone():
    camera = pinhole(FR1)
    frame = Frame(0, 0, np.zeros((480, 640, 3), np.uint8), camera, depth=np.ones((480, 640), np.float32),
                  depth_intrinsics=camera)
    assert undistort_frame(frame) is frame


def test_depth_with_its_own_camera_is_undistorted_with_its_own_model():
    depth_camera = dataclasses.replace(FR1, width=320, height=240, fx=260.0, fy=260.0, cx=160.0, cy=120.0)
    frame = Frame(0, 0, np.zeros((480, 640, 3), np.uint8), pinhole(FR1), depth=np.ones((240, 320), np.float32),
                  depth_intrinsics=depth_camera)
    out = undistort_frame(frame)
    assert out.rgb is frame.rgb and out.intrinsics == frame.intrinsics
    assert out.depth.shape == (240, 320) and out.depth_intrinsics == pinhole(depth_camera)
    assert np.isnan(out.depth[0, 0]) and out.depth[120, 160] == 1.0


def test_a_fisheye_is_undistorted_and_an_unknown_model_refused_by_name():
    fisheye = dataclasses.replace(FR1, distortion_model="equidistant", distortion=(0.1, 0.0, 0.0, 0.0))
    image = np.zeros((480, 640), np.float32)
    image[200:280, 420:500] = 1.0  # right of the centre: a fisheye (k1 < 1/3) records it nearer the centre
    out = undistort_image(image, fisheye, nearest=True)
    assert out[240, 320] == 0 and out.sum() > 0 and np.nonzero(out)[1].mean() > np.nonzero(image)[1].mean() + 2
    unknown = dataclasses.replace(FR1, distortion_model="kannala_brandt8")
    with pytest.raises(ValueError, match="kannala_brandt8"):
        undistort_image(image, unknown)
    with pytest.raises(ValueError, match="320x240"):
        undistort_image(np.zeros((240, 320), np.float32), FR1)
