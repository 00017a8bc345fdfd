"""A keyframe taken in a fast turn is replaced by the first calm frame (`sharp_speed_deg_s`)."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from scenevggt.geometry.config import GeometryConfig
from scenevggt.errors import ConfigError
from scenevggt.geometry.rgbd_backend import tracker_settings
from scenevggt.geometry.rgbd_tracker import KeyframeTracker, TrackerSettings
from scenevggt.testing.toy_scene import ToyRoom, yawed_view

K = CameraIntrinsics(160, 120, 136.0, 136.0, 79.5, 59.5)
FRAME_NS = 33_333_333
# Yaw per frame: still, a turn at 4 deg a frame (120 deg/s), still again.
YAWS = [0.0, 0.0, 0.0, 4.0, 8.0, 12.0, 16.0, 16.0, 16.0, 16.0, 16.0]



@pytest.fixture(scope="module")
def views():
    room = ToyRoom(K)
    return [room.render(yawed_view(deg)) for deg in YAWS]


def _run(views, sharp_speed: float) -> tuple[list[str], list[float]]:
    tracker = KeyframeTracker(TrackerSettings(sharp_speed_deg_s=sharp_speed))
    statuses, speeds = [], []
    for i, (rgb, depth) in enumerate(views):
        statuses.append(tracker.track(rgb, depth.astype(np.float32), K, i * FRAME_NS).status)
        speeds.append(tracker.keyframe_speed)
    return statuses, speeds


def test_the_first_calm_frame_replaces_a_keyframe_made_in_a_fast_turn(views):
    off, _ = _run(views, 0.0)
    on, speeds = _run(views, 30.0)
    turn_keyframes = [i for i in range(3, 7) if off[i] == "keyframe"]
    assert turn_keyframes, off  # the turn passed the 10 deg renewal, so a keyframe was made in it
    assert off[7] == "tracked" and off[8:] == ["tracked"] * 3  # without the rule the blurred keyframe stays
    assert on[:7] == off[:7]  # the rule changes nothing before the camera calms down
    assert on[7] == "keyframe"  # the first still frame after the turn
    assert speeds[6] > 30.0 > 15.0 > speeds[7]  # made at ~120 deg/s, replaced at rest
    assert on[8:] == ["tracked"] * 3  # once: the new keyframe is sharp


def test_a_fast_step_that_makes_no_keyframe_changes_nothing(views):
    slow = [views[0]] * 3 + [views[3]] * 3  # one 4 deg step: 120 deg/s for one frame, no keyframe in it
    statuses, _ = _run(slow, 30.0)
    assert statuses.count("keyframe") == 0, statuses


def test_the_setting_reaches_the_tracker_and_is_validated():
    assert tracker_settings(GeometryConfig(rgbd_sharp_speed_deg_s=45.0)).sharp_speed_deg_s == 45.0
    assert tracker_settings(GeometryConfig()).sharp_speed_deg_s > 0  # on by default
    with pytest.raises(ConfigError, match="rgbd_sharp_speed_deg_s"):
        GeometryConfig(rgbd_sharp_speed_deg_s=-1.0)


def _shifted(metres: float) -> np.ndarray:
    return yawed_view(0.0, metres)


@pytest.fixture(scope="module")
def teleport():
    room = ToyRoom(K)
    return [room.render(_shifted(x)) for x in (0.0, 0.0, 0.0, 0.2)]


@pytest.mark.parametrize("max_jump_m, expected", [(1.0, "keyframe"), (0.15, "failed")])
def test_a_registration_far_off_the_motion_model_is_a_failure(teleport, max_jump_m, expected):
    """The last view is 20 cm to the side of a camera at rest: a hand-held camera cannot get there in a frame,
    so whatever the registration finds there is a wrong convergence (on the realistic scene, seed 1: 0.6 m off
    at 0.54 fitness, and the track never came back). With the gate opened up, the same registration is taken."""
    tracker = KeyframeTracker(TrackerSettings(max_jump_m=max_jump_m))
    for i, (rgb, depth) in enumerate(teleport):
        result = tracker.track(rgb, depth.astype(np.float32), K, i * FRAME_NS)
    assert result.status == expected
    if expected == "failed":  # the frame keeps the motion model's pose: at rest (poses are in the first camera)
        assert np.linalg.norm(result.T_world_camera[:3, 3]) < 1e-3
    else:  # the registration itself was right: it found the shifted camera
        assert np.linalg.norm(result.T_world_camera[:3, 3] - (np.linalg.inv(yawed_view(0.0)) @ _shifted(0.2))[:3, 3]) < 0.02


@pytest.mark.parametrize("max_jump_m, expected", [(None, "failed"), (0.15, "tracked")])
def test_the_default_gate_refuses_an_8_cm_jump(max_jump_m, expected):
    """8 cm in one 30 Hz frame needs ~150 m/s^2: the default gate (6 cm) calls it failed; 15 cm let such jumps
    through on TUM fr1/rpy (a weak registration 80 mm off the truth, kept for ten frames)."""
    room = ToyRoom(K)
    views = [room.render(_shifted(x)) for x in (0.0, 0.0, 0.0, 0.08)]
    settings = TrackerSettings() if max_jump_m is None else TrackerSettings(max_jump_m=max_jump_m)
    tracker = KeyframeTracker(settings)
    for i, (rgb, depth) in enumerate(views):
        result = tracker.track(rgb, depth.astype(np.float32), K, i * FRAME_NS)
    assert result.status == expected


def test_a_weak_frame_after_a_colour_only_one_is_retried_against_the_last_depth_frame():
    """The keyframe is 16 deg behind and the frame before has no depth: the retry goes to the last frame that had
    depth (8 deg behind), whose registration overlaps more, and that is the one kept."""
    room = ToyRoom(K)
    yaws = [0.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0]
    views = [room.render(yawed_view(deg)) for deg in yaws]
    tracker = KeyframeTracker(TrackerSettings(keyframe_angle_deg=20.0, renew_overlap=0.95))
    for i, (rgb, depth) in enumerate(views):
        depth_in = None if yaws[i] == 12.0 else depth.astype(np.float32)
        if yaws[i] == 16.0:
            assert tracker.previous[0] is None and tracker.last_depth is not None  # after the colour-only frame
            last_image, last_pose = tracker.last_depth
            key_image, key_pose = tracker.keyframe
        result = tracker.track(rgb, depth_in, K, i * FRAME_NS)
    image = tracker.last_depth[0]
    guess = result.T_world_camera
    _, from_keyframe = tracker._align((key_image, key_pose), image, guess)
    _, from_last_depth = tracker._align((last_image, last_pose), image, guess)
    assert from_last_depth > from_keyframe  # the nearer frame overlaps more...
    assert result.fitness == pytest.approx(from_last_depth, abs=0.02)  # ... and its registration was kept
    assert result.status == "keyframe"  # weak against the keyframe: renewed
