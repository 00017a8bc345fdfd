"""Registration fitness is the inlier fraction of the pixels that HAVE depth (issue 11, realistic sensor).

A Kinect loses the far wall, dark surfaces and depth edges: on the realistic synthetic scene only about
40 % of the pixels carry depth, and Open3D's fitness (inliers over all pixels) sat at 0.30-0.31 for good
registrations, right on the failure threshold of 0.3, so frames were called failed at random and
replaced by the motion-model guess.
"""

from __future__ import annotations

import numpy as np
import pytest

from scenevggt.geometry.rgbd_odometry import register, valid_depth_fraction, wrap
from scenevggt.geometry.sensor_depth import depth_on_colour_grid
from scenevggt.testing.toy_scene import toy_frames


@pytest.fixture(scope="module")
def pair():
    frames = list(toy_frames(3, 160, 120))
    a, b = frames[0], frames[2]
    truth = np.linalg.inv(a.gt_T_world_camera) @ b.gt_T_world_camera
    return a, b, depth_on_colour_grid(a), depth_on_colour_grid(b), truth


def test_valid_depth_fraction_counts_usable_depth_only():
    depth = np.full((10, 10), np.nan, np.float32)
    depth[:5] = 2.0
    depth[0, :4] = 7.0  # beyond depth_max
    depth[1, 0] = 0.0
    image = wrap(np.zeros((10, 10, 3), np.uint8), depth, None)
    assert valid_depth_fraction(image, 6.0) == pytest.approx(45 / 100)
    assert valid_depth_fraction(wrap(np.zeros((4, 4, 3), np.uint8), np.full((4, 4), np.nan, np.float32), None),
                                6.0) == pytest.approx(1 / 16)  # no depth: one pixel's worth, no division by 0


def test_fitness_does_not_fall_with_the_share_of_pixels_that_have_depth(pair):
    a, b, da, db, truth = pair
    full = register(wrap(a.rgb, da, a.intrinsics), wrap(b.rgb, db, b.intrinsics), np.eye(4))
    holed_a, holed_b = da.copy(), db.copy()
    holed_a[:70], holed_b[:70] = np.nan, np.nan  # the top 58 % lost, as a far wall beyond a Kinect's range
    source = wrap(a.rgb, holed_a, a.intrinsics)
    holed = register(source, wrap(b.rgb, holed_b, b.intrinsics), np.eye(4), min_fitness=0.6)
    assert valid_depth_fraction(source, 6.0) < 0.45
    assert full.ok and holed.ok  # measured 0.946 and 0.932
    assert holed.fitness == pytest.approx(full.fitness, abs=0.05)
    assert holed.fitness * valid_depth_fraction(source, 6.0) < 0.45  # Open3D's own number: would have failed
    assert np.linalg.norm(holed.T_source_target[:3, 3] - truth[:3, 3]) < 0.01  # measured 3.9 mm


def test_a_registration_without_overlap_still_fails(pair):
    a, b, da, db, _ = pair
    holed = da.copy()
    holed[:70] = np.nan
    unrelated = wrap(b.rgb[::-1, ::-1].copy(), db[::-1, ::-1].copy(), b.intrinsics)  # the view upside down
    out = register(wrap(a.rgb, holed, a.intrinsics), unrelated, np.eye(4))
    assert not out.ok and out.fitness < 0.3  # measured 0.0


def test_a_failed_frame_does_not_extrapolate_its_motion_again():
    """A failed frame's pose is the constant-velocity guess; keeping that velocity made every later guess run
    further off (realistic scene, seed 1 at 320x240: 14 failures in a row, 1.5 m of error). After a failure
    the motion model starts from rest, and tracking picks up again."""
    from scenevggt.geometry.rgbd_odometry import downsample
    from scenevggt.geometry.rgbd_tracker import KeyframeTracker, TrackerSettings

    frames = list(toy_frames(8, 160, 120))
    tracker = KeyframeTracker(TrackerSettings())
    statuses = []
    for i, f in enumerate(frames):
        rgb, depth = f.rgb, depth_on_colour_grid(f)
        if i == 4:  # a frame that cannot be registered: the view upside down
            rgb, depth = rgb[::-1, ::-1].copy(), depth[::-1, ::-1].copy()
        rgb, depth, K = downsample(rgb, depth, f.intrinsics, 0)
        statuses.append(tracker.track(rgb, depth, K, f.timestamp_ns).status)
        if i == 3:
            assert np.linalg.norm(tracker.velocity.angular) > 0  # it was moving
        if i == 4:
            assert statuses[-1] == "failed"
            assert not np.any(tracker.velocity.angular) and not np.any(tracker.velocity.linear)
    # the garbage frame becomes the keyframe, so the next one fails against it too; then tracking is back
    assert "failed" not in statuses[6:], statuses
