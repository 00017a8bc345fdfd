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
