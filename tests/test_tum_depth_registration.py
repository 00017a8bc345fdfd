"""Real Kinect data: after conversion, TUM fr1/rpy depth lies on its colour image, pixel for pixel.

Where depth jumps (an object's outline against what is behind it) the colour image has an edge too. The
vertical shift of the depth image that puts its jumps on the strongest colour gradients is how far depth and
colour are misregistered; the fr1/rpy turns are mostly roll and yaw, whose blur smears columns, so the
vertical shift is the sharp one. Measured over the whole sequence: 4 px paired 1:1 (TUM's 1:1 registration),
16 px with depth resampled from the ROS default intrinsics to the colour camera's (what this converter did
before). The frames here are paired within 3 ms, so motion adds less than a pixel.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from converters.tum.cameras import ROS_DEFAULT
from data_schemas.frames import FrameSource
from scenevggt.cli import main
from scenevggt.geometry.sensor_depth import depth_on_colour_grid

SHIFTS = range(-24, 25, 2)


def best_vertical_shift(pairs: list[tuple[np.ndarray, np.ndarray]]) -> int:
    """The shift (rows; negative moves depth up) maximising the colour gradient under the depth jumps."""
    score = dict.fromkeys(SHIFTS, 0.0)
    for grey, depth in pairs:
        g = cv2.magnitude(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
        z = np.nan_to_num(depth, nan=0.0).astype(np.float32)
        dz = cv2.magnitude(cv2.Sobel(z, cv2.CV_32F, 1, 0), cv2.Sobel(z, cv2.CV_32F, 0, 1))
        valid = cv2.erode((z > 0).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        jumps = ((dz > 0.3 * np.maximum(z, 0.1)) & valid).astype(np.float32)
        m = max(SHIFTS)
        for dy in SHIFTS:
            moved = np.roll(jumps, dy, axis=0)[m:-m, m:-m]
            score[dy] += float((moved * g[m:-m, m:-m]).sum() / max(moved.sum(), 1.0))
    return max(score, key=lambda dy: score[dy])


@pytest.fixture(scope="module")
def recording(tmp_path_factory, fixtures_dir):
    out = tmp_path_factory.mktemp("reg") / "rpy.mcap"
    assert main(["convert", "tum", str(fixtures_dir / "tum_fr1_rpy_first90"), "--camera", "fr1", "-o", str(out)]) == 0
    return out


def _pairs(recording, remap_from=None):
    pairs = []
    for f in FrameSource(recording, load_instances=False, undistort=True):
        if f.depth is None or abs(f.depth_timestamp_ns - f.timestamp_ns) > 3_000_000 or f.index % 3:
            continue
        if remap_from is not None:
            f = dataclasses.replace(f, depth_intrinsics=remap_from)
        grey = cv2.cvtColor(f.rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
        pairs.append((grey, depth_on_colour_grid(f)))
    assert len(pairs) >= 8
    return pairs


def test_converted_depth_lies_on_its_colour_image(recording):
    frames = FrameSource(recording, load_instances=False, undistort=True)
    first = next(iter(frames))
    assert first.depth_intrinsics == first.intrinsics  # registered: one camera, undistorted as one
    assert abs(best_vertical_shift(_pairs(recording))) <= 6


def test_the_measure_sees_the_ros_default_resampling_misregister(recording):
    """The same measure on depth resampled from the ROS default intrinsics finds it far off."""
    assert best_vertical_shift(_pairs(recording, remap_from=ROS_DEFAULT)) <= -12
