"""The re-align after depth re-timing (a keyframe's first frame) runs only the finest pyramid levels when
`rgbd_realign_levels` says so: it starts from the first alignment's result, so the coarse levels, which
exist to pull a distant guess in, have nothing left to do."""

from __future__ import annotations

import numpy as np
import pytest

import scenevggt.geometry.rgbd_tracker as rgbd_tracker
from data_schemas.records import CameraIntrinsics
from data_schemas.transforms import rotation_angle
from scenevggt.errors import ConfigError
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.rgbd_backend import tracker_settings
from scenevggt.geometry.rgbd_odometry import ITERATIONS
from scenevggt.geometry.rgbd_tracker import KeyframeTracker
from scenevggt.testing.toy_scene import ToyRoom, yawed_view

K = CameraIntrinsics(160, 120, 136.0, 136.0, 79.5, 59.5)
LAGS_S = (0.012, 0.004, 0.015, 0.009, 0.018)  # depth after colour: every frame is re-timed


def _pose(t: float) -> np.ndarray:
    return yawed_view(40.0 * t, eye_z=-1.2)


@pytest.fixture(scope="module")
def frames():
    room = ToyRoom(K)
    out = []
    for i, lag in enumerate(LAGS_S):
        t = i / 30
        rgb, _ = room.render(_pose(t))
        _, depth = room.render(_pose(t + lag))
        ts = 1_000_000_000 + round(t * 1e9)
        out.append((rgb, depth.astype(np.float32), ts, ts + round(lag * 1e9), _pose(t)))
    return out


def _track(frames, levels, monkeypatch):
    schedules = []
    original = rgbd_tracker.register

    def recording(source, target, guess, method, iterations, *args, **kwargs):
        schedules.append(tuple(iterations))
        return original(source, target, guess, method, iterations, *args, **kwargs)

    monkeypatch.setattr(rgbd_tracker, "register", recording)
    tracker = KeyframeTracker(tracker_settings(GeometryConfig(rgbd_realign_levels=levels)))
    poses = [tracker.track(rgb, depth, K, t, td).T_world_camera for rgb, depth, t, td, _ in frames]
    return schedules, poses


def test_the_realign_runs_the_finest_levels_only(frames, monkeypatch):
    schedules, poses = _track(frames, 2, monkeypatch)
    # frame 1 against the first keyframe: the full pyramid, then the re-align on the two finest levels
    assert schedules[:2] == [ITERATIONS, ITERATIONS[-2:]]
    assert all(s == ITERATIONS for s in schedules[2:])  # later frames: one full registration each
    truth0 = frames[0][4]
    for pose, frame in zip(poses, frames):  # measured: at most 5.3 mm and 0.18 deg (all levels: 4.8 mm, 0.12 deg)
        E = np.linalg.inv(np.linalg.inv(truth0) @ frame[4]) @ pose
        assert np.linalg.norm(E[:3, 3]) < 0.01 and np.degrees(rotation_angle(E[:3, :3])) < 0.5


def test_zero_keeps_the_full_pyramid_for_the_realign(frames, monkeypatch):
    schedules, _ = _track(frames, 0, monkeypatch)
    assert schedules[:2] == [ITERATIONS, ITERATIONS]


def test_more_levels_than_the_pyramid_has_are_refused():
    with pytest.raises(ConfigError, match="rgbd_realign_levels must be in"):
        GeometryConfig(rgbd_realign_levels=len(ITERATIONS) + 1)
