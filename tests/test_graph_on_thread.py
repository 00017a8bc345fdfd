"""The keyframe graph on its own thread: the same loops and poses as waiting for it, deterministic, stopped cleanly."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from data_schemas.transforms import rotation_angle
from scenevggt.geometry.rgbd_backend import tracker_settings
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.rgbd_tracker import KeyframeTracker, TrackerSettings
from scenevggt.testing.toy_scene import ToyRoom, yawed_view

K = CameraIntrinsics(160, 120, 136.0, 136.0, 79.5, 59.5)
FRAME_NS = 33_333_333
# Out to 36 deg and back: keyframes every ~10 deg, and the way back meets the keyframes of the way out.
YAWS = [1.5 * i for i in range(25)] + [36.0 - 1.5 * i for i in range(1, 25)]


@pytest.fixture(scope="module")
def views():
    room = ToyRoom(K)
    return [room.render(yawed_view(deg, 0.0005 * i)) for i, deg in enumerate(YAWS)]


def _run(views, on_thread: bool):
    tracker = KeyframeTracker(TrackerSettings(graph_on_thread=on_thread))
    out = [tracker.track(rgb, depth.astype(np.float32), K, i * FRAME_NS) for i, (rgb, depth) in enumerate(views)]
    tracker.close()
    return tracker, np.stack([r.T_world_camera for r in out]), [r.status for r in out]


def test_on_a_thread_it_closes_the_same_loops_and_gives_the_same_poses(views):
    waited, poses_waited, status_waited = _run(views, on_thread=False)
    threaded, poses, status = _run(views, on_thread=True)
    assert waited.graph.loops > 0 and threaded.graph.loops == waited.graph.loops
    assert status == status_waited
    keyframes = [i for i, s in enumerate(status) if s == "keyframe"]
    lagged = 0
    for i in range(len(views)):
        rel = np.linalg.inv(poses_waited[i]) @ poses[i]
        if i in keyframes:  # a keyframe's own loop correction arrives with the next frame
            lagged += np.linalg.norm(rel[:3, 3]) > 1e-3
            continue
        assert np.linalg.norm(rel[:3, 3]) < 1e-6 and np.degrees(rotation_angle(rel[:3, :3])) < 1e-4, i
    assert lagged > 0  # the loops moved some keyframes by millimetres: the frames after them got it all the same


def test_on_a_thread_the_output_is_deterministic_and_the_thread_stops(views):
    _, first, _ = _run(views, on_thread=True)
    _, second, _ = _run(views, on_thread=True)
    np.testing.assert_array_equal(first, second)
    assert not [t for t in threading.enumerate() if t.name.startswith("keyframe-graph")]


def test_it_is_off_by_default_and_can_be_turned_on():
    assert not tracker_settings(GeometryConfig()).graph_on_thread
    assert tracker_settings(GeometryConfig(rgbd_graph_on_thread=True)).graph_on_thread
