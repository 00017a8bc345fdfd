"""A block's frames tracked before a loop closure (later in the same block) leave with their keyframes where the
pose graph put them; frames tracked after it, repeated keyframes and lists without an optimisation are as
tracked; `rgbd_reanchor=False` keeps every pose as tracked."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.keyframe_graph import GraphSettings, KeyframeGraph, _Edge, _Node
from scenevggt.geometry.rgbd_odometry import StoredImage
from scenevggt.geometry.rgbd_backend import RGBDBackend
from scenevggt.geometry.rgbd_tracker import KeyframeTracker, TrackedFrame, TrackerSettings, reanchored
from scenevggt.testing.toy_scene import toy_frames
from scripted_tracking import ScriptedTracker as _ScriptedTracker, yaw_pose as _pose


@pytest.fixture(scope="module")
def frames():
    return list(toy_frames(8, 64, 48))


def _poses(frames, reanchor: bool, lists) -> list[np.ndarray]:
    backend = RGBDBackend(GeometryConfig(rgbd_reanchor=reanchor))
    backend.tracker.track = _ScriptedTracker(backend)  # type: ignore[method-assign]
    out = []
    for lst in lists:
        pred = backend.predict(lst)
        first = backend._poses[lst[0].index]
        out.append([first @ np.linalg.inv(E) for E in pred.E_camera_world])
    backend.close()
    return out


def test_frames_before_a_loop_closure_in_their_block_move_with_their_keyframe(frames):
    (block,) = _poses(frames, True, [frames[:6]])
    for i in range(4):  # tracked before the optimisation: keyframe 1 went from the origin to x = 5 cm
        np.testing.assert_allclose(block[i], _pose(0.05) @ _pose(0.01 * i, 2.0 * i), atol=1e-12)
    for i in (4, 5):  # tracked after it: as tracked
        np.testing.assert_allclose(block[i], _pose(0.01 * i, 2.0 * i), atol=1e-12)


def test_off_every_pose_is_as_tracked(frames):
    (block,) = _poses(frames, False, [frames[:6]])
    for i in range(6):
        np.testing.assert_allclose(block[i], _pose(0.01 * i, 2.0 * i), atol=1e-12)


def test_a_block_without_an_optimisation_is_as_tracked_and_a_repeated_keyframe_keeps_its_pose(frames):
    first, second = _poses(frames, True, [frames[:3], [frames[2]] + frames[3:6]])
    for i in range(3):  # the optimisation comes at frame 4: none within the first list
        np.testing.assert_allclose(first[i], _pose(0.01 * i, 2.0 * i), atol=1e-12)
    # Second list: the repeated frame 2 keeps the pose it left with; frame 3 (tracked before the optimisation in
    # this list) moves with keyframe 1; frames 4 and 5 are as tracked.
    np.testing.assert_allclose(second[0], _pose(0.02, 4.0), atol=1e-12)
    np.testing.assert_allclose(second[1], _pose(0.05) @ _pose(0.03, 6.0), atol=1e-12)
    np.testing.assert_allclose(second[2], _pose(0.04, 8.0), atol=1e-12)
    np.testing.assert_allclose(second[3], _pose(0.05, 10.0), atol=1e-12)


def test_reanchored_keeps_the_tracked_pose_where_the_graph_lost_the_keyframe():
    tracked = TrackedFrame(_pose(0.3, 5.0), "tracked", 1.0, 7, _pose(0.01))
    np.testing.assert_array_equal(reanchored(tracked, None), tracked.T_world_camera)
    np.testing.assert_array_equal(reanchored(tracked, {8: np.eye(4)}), tracked.T_world_camera)  # trimmed
    np.testing.assert_allclose(reanchored(tracked, {7: _pose(1.0)}), _pose(1.01), atol=1e-12)
    first = TrackedFrame(_pose(0.2), "first", 0.0)  # before any keyframe: nothing to hang from
    np.testing.assert_array_equal(reanchored(first, {1: _pose(1.0)}), first.T_world_camera)


def test_the_real_tracker_hangs_each_frame_from_its_keyframe(frames):
    tracker = KeyframeTracker(TrackerSettings())
    results = [(tracker.track(f.rgb, f.depth, f.intrinsics, f.timestamp_ns), tracker.graph.optimised)
               for f in frames]
    checked = 0
    for result, optimised in results:
        assert result.keyframe is not None and result.T_keyframe_camera is not None
        if optimised is not tracker.graph.optimised:
            continue  # its keyframe may have moved since
        node = tracker.graph._node(result.keyframe)  # hanging it from its keyframe's pose gives the tracked pose
        assert node is not None
        np.testing.assert_allclose(node.pose @ result.T_keyframe_camera, result.T_world_camera, atol=1e-9)
        checked += 1
    assert checked >= len(frames) // 2
    assert len({r.keyframe for r, _ in results}) >= 2  # the toy camera moves enough to renew its keyframe


def test_each_optimisation_leaves_its_own_poses_which_later_ones_do_not_change():
    rgb = np.zeros((4, 4, 3), np.uint8)
    stored = StoredImage(rgb, np.ones((4, 4), np.uint16), CameraIntrinsics(4, 4, 4.0, 4.0, 2.0, 2.0))
    graph = KeyframeGraph(GraphSettings())
    assert graph.optimised is None
    graph.nodes = [_Node(1, stored, None, np.eye(4), 1.0), _Node(2, stored, None, _pose(0.1), 1.0)]
    graph.edges = [_Edge(1, 2, np.linalg.inv(_pose(0.1)), np.eye(6) * 100, False)]
    graph._optimise()
    first = graph.optimised
    assert first is not None and set(first) == {1, 2}
    np.testing.assert_allclose(first[2], _pose(0.1), atol=1e-6)
    saved = {k: v.copy() for k, v in first.items()}
    graph.nodes[1].pose = _pose(0.5)  # a later state, optimised again
    graph._optimise()
    assert graph.optimisations == 2 and graph.optimised is not first
    for key in saved:
        np.testing.assert_array_equal(first[key], saved[key])
