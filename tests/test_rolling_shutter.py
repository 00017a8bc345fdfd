"""Undoing a rolling shutter: the resampled image is the one a global shutter at the stamp would have seen."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from converters.synthetic.colour_camera import READOUT_S as READOUT
from converters.synthetic.colour_camera import row_times_s
from scenevggt.geometry.rolling_shutter import global_shutter_colour, shear_px, source_pixels

K = CameraIntrinsics(320, 240, 262.0, 262.0, 159.5, 119.5)


def _texture(seed: int = 3) -> np.ndarray:
    """A smooth random texture (bilinear resampling of it is exact to well under a grey level)."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (30, 40, 3)).astype(np.float32)
    return cv2.resize(small, (K.width, K.height), interpolation=cv2.INTER_CUBIC)


def _rolling_shutter_view(image: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """What a rolling-shutter camera turning at omega records of a scene at infinity whose global-shutter image
    at the stamp is `image`: row v sees it from the camera turned by exp(omega * tau(v)) (exact rotation), with
    the row times of the synthetic scene's rolling shutter."""
    from scipy.spatial.transform import Rotation

    out = np.zeros_like(image)
    times = row_times_s(K.height)
    u = np.arange(K.width, dtype=np.float64)
    for v in range(K.height):
        R = Rotation.from_rotvec(omega * times[v]).as_matrix()
        rays = np.stack([(u - K.cx) / K.fx, np.full_like(u, (v - K.cy) / K.fy), np.ones_like(u)], axis=1)
        seen = rays @ R.T  # the ray in the camera at the stamp
        mu = (K.fx * seen[:, 0] / seen[:, 2] + K.cx).astype(np.float32)[None, :]
        mv = (K.fy * seen[:, 1] / seen[:, 2] + K.cy).astype(np.float32)[None, :]
        out[v] = cv2.remap(image, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]
    return out


@pytest.mark.parametrize("omega", [np.array([0.0, 1.2, 0.0]), np.array([0.6, -0.5, 0.4])])
def test_the_global_shutter_image_is_recovered(omega):
    truth = _texture()
    recorded = _rolling_shutter_view(truth, omega)
    corrected = global_shutter_colour(np.clip(recorded, 0, 255).astype(np.uint8), K, omega, READOUT)
    inner = (slice(20, -20), slice(20, -20))
    before = np.abs(recorded - truth)[inner].mean()
    after = np.abs(corrected.rgb.astype(np.float32) - truth)[inner].mean()
    assert shear_px(K, omega, READOUT) > 2  # a shear worth undoing
    assert after < 1.5 and after < before / 8, (before, after)  # resampled twice, and quantised


def test_the_middle_row_stays_and_the_shear_is_the_turn_during_half_the_readout():
    omega = np.array([0.0, 1.0, 0.0])  # turning right: the scene moves left over the exposure of later rows
    su, sv = source_pixels(K, omega, READOUT)
    middle = int(K.cy)
    assert np.abs(su[middle, 150:170] - np.arange(150, 170)).max() < 0.05
    top_shift = float(su[0, 160] - 160)
    bottom_shift = float(su[-1, 160] - 160)
    # row 0 was read READOUT/2 before the stamp: the camera pointed omega * READOUT/2 further left
    expected = K.fx * np.tan(omega[1] * READOUT / 2)
    assert top_shift == pytest.approx(expected, rel=0.02) and bottom_shift == pytest.approx(-expected, rel=0.02)


def test_no_readout_or_no_turn_leaves_the_image_alone():
    rgb = np.clip(_texture(), 0, 255).astype(np.uint8)
    for omega, readout in ((np.array([0.0, 1.0, 0.0]), 0.0), (np.zeros(3), READOUT)):
        out = global_shutter_colour(rgb, K, omega, readout)
        assert out.rgb is rgb and out.outside is None


def test_pixels_with_no_recorded_colour_are_marked():
    omega = np.array([2.0, 0.0, 0.0])  # a fast pitch: the top and bottom rows come from outside the image
    out = global_shutter_colour(np.zeros((K.height, K.width, 3), np.uint8), K, omega, READOUT)
    assert out.outside is not None
    assert out.outside[0].all() or out.outside[-1].all()
    assert not out.outside[K.height // 2, 1:-1].any()
