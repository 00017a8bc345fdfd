"""Keyframe choice by ORB feature count (paper, Global alignment): a blurred frame loses to a sharp one, at
full size and at the reduced width the stream counts on."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scenevggt.geometry.config import GeometryConfig
from scenevggt.errors import ConfigError
from scenevggt.geometry.keyframes import block_keyframes, orb_feature_count, select_keyframes


@pytest.fixture(scope="module")
def sharp_and_blurred(fixtures_dir):
    path = sorted((fixtures_dir / "tum_fr1_rpy_first90" / "rgb").glob("*.png"))[0]
    sharp = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    kernel = np.zeros((1, 15), np.float32)
    kernel[0] = 1 / 15  # a horizontal motion blur of 15 px, as in a fast pan
    return sharp, [cv2.filter2D(sharp, -1, kernel), cv2.GaussianBlur(sharp, (0, 0), 3)]


@pytest.mark.parametrize("width", [0, 320])  # at 160 px a 15 px blur is 4 px: too small to count on
def test_blur_costs_features_at_every_counting_width(sharp_and_blurred, width):
    sharp, blurred = sharp_and_blurred
    n_sharp = orb_feature_count(sharp, width=width)
    assert n_sharp > 100
    for image in blurred:
        assert orb_feature_count(image, width=width) < 0.7 * n_sharp
    counts = [orb_feature_count(im, width=width) for im in (blurred[0], sharp, blurred[1])]
    assert select_keyframes(counts, 1) == [1]  # the sharp frame is the keyframe


def test_reduced_width_counts_the_reduced_image(sharp_and_blurred):
    sharp, _ = sharp_and_blurred
    grey = cv2.resize(cv2.cvtColor(sharp, cv2.COLOR_RGB2GRAY), (320, 240), interpolation=cv2.INTER_AREA)
    assert orb_feature_count(sharp, width=320) == len(cv2.ORB.create(nfeatures=5000).detect(grey, None))
    assert orb_feature_count(sharp, width=0) == orb_feature_count(sharp, width=640)  # no enlarging, no-op at size


def test_selection_rules():
    assert select_keyframes([5, 9, 9, 1], 2) == [1, 2]
    assert select_keyframes([7, 3, 7], 1) == [0]  # ties go to the earlier frame
    assert select_keyframes([1, 5, 2, 8, 3, 4], 2, "orb_uniform") == [1, 3]
    assert select_keyframes([1, 2, 3], 2, "previous_block") == [0, 1, 2]
    assert select_keyframes([], 1) == []
    with pytest.raises(ConfigError, match="orb_width"):
        GeometryConfig(orb_width=-1)


def test_a_frame_without_depth_is_not_chosen_while_the_block_has_depth(sharp_and_blurred):
    from data_schemas.records import CameraIntrinsics, Frame

    sharp, blurred = sharp_and_blurred
    K = CameraIntrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
    depth = np.full((480, 640), 1.5, np.float32)

    def frame(i, rgb, with_depth):
        return Frame(index=i, timestamp_ns=i, rgb=rgb, intrinsics=K, depth=depth if with_depth else None)

    block = [frame(0, blurred[0], True), frame(1, sharp, False), frame(2, blurred[1], True)]
    counts = [orb_feature_count(f.rgb) for f in block]
    assert max(counts) == counts[1]  # the sharpest frame is the one the sensor gave no depth
    chosen = block_keyframes(block, 1, "orb")
    assert chosen == [int(np.argmax([counts[0], -1, counts[2]]))]
    assert block_keyframes([frame(i, f.rgb, False) for i, f in enumerate(block)], 1, "orb") == [1]  # RGB only
