"""The tracker's keyframe pose graph: loop edges pull drifted keyframes back; memory stays bounded."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from scenevggt.geometry.keyframe_graph import GraphSettings, KeyframeGraph
from scenevggt.geometry.rgbd_odometry import StoredImage, register, wrap
from data_schemas.transforms import rotation_angle
from scenevggt.testing.toy_scene import ToyRoom, yawed_view

K = CameraIntrinsics(160, 120, 136.0, 136.0, 79.5, 59.5)



@pytest.fixture(scope="module")
def room():
    return ToyRoom(K)


def _image(room, T):
    rgb, depth = room.render(T)
    return wrap(rgb, depth.astype(np.float32), K)


def _register(source, target, guess):
    out = register(source, target, guess)
    return (out.T_source_target if out.ok else None), out.fitness


def _drifted(T: np.ndarray, metres: float, deg: float) -> np.ndarray:
    D = np.eye(4)
    a = np.radians(deg)
    D[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    D[:3, 3] = [metres, -metres, 0.0]
    return D @ T


def _error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    E = np.linalg.inv(T_true) @ T_est
    return float(np.linalg.norm(E[:3, 3])), float(np.degrees(rotation_angle(E[:3, :3])))


def test_a_loop_edge_pulls_the_drifted_keyframe_back(room):
    """Keyframes A, B, C where C returns to A's view; the chain gave C (and B) 1.5 cm / 0.8 deg of drift.

    The cycle's error is shared by its three edges (two odometry links, one loop edge of similar weight),
    so C ends about a third of its drift away from the truth.
    """
    truth = [yawed_view(0.0), yawed_view(14.0, 0.05), yawed_view(3.0, 0.02)]
    drift = [(0.0, 0.0), (0.008, 0.4), (0.015, 0.8)]
    graph = KeyframeGraph(GraphSettings(skip_recent=1, window=10))
    images = [_image(room, T) for T in truth]
    corrected = []
    for key, (T, (m, d), image) in enumerate(zip(truth, drift, images)):
        pose = _drifted(T, m, d)
        corrected.append(graph.add(key, image, pose, _register, tracked_from=key - 1 if key else None))
    assert graph.loops == 1 and graph.optimisations == 1
    before_m, before_deg = _error(_drifted(truth[2], *drift[2]), truth[2])
    after_m, after_deg = _error(corrected[2], truth[2])
    assert before_m > 0.02 and before_deg > 0.79
    assert after_m < before_m / 2 and after_deg < before_deg / 2
    assert _error(corrected[0], truth[0])[0] < 1e-9  # the oldest keyframe is the fixed reference
    # The final state holds every keyframe where the optimisation put it: B, added before the loop closed and
    # never returned by `add` again, moved too (a frame hanging from it moves with it in the final trajectory).
    final = graph.final_poses()
    assert sorted(final) == [0, 1, 2]
    np.testing.assert_array_equal(final[2], corrected[2])
    assert _error(final[1], truth[1])[0] < _error(corrected[1], truth[1])[0] / 2


def test_no_loop_is_closed_against_an_unrelated_view(room):
    """A candidate whose registration fails (a view of another wall) adds no edge and moves nothing."""
    graph = KeyframeGraph(GraphSettings(skip_recent=1, window=10, loop_angle_deg=180.0, loop_distance_m=5.0))
    poses = [yawed_view(0.0), yawed_view(14.0), yawed_view(180.0)]
    for key, T in enumerate(poses):
        out = graph.add(key, _image(room, T), T, _register, tracked_from=key - 1 if key else None)
        assert np.array_equal(out, T)
    assert graph.loops == 0 and graph.optimisations == 0


def test_the_graph_holds_a_bounded_window(room):
    image = _image(room, yawed_view(0.0))
    graph = KeyframeGraph(GraphSettings(window=5, loop_angle_deg=0.001))

    def never(source, target, guess):
        raise AssertionError("no candidate is within 0.001 deg")

    for key in range(12):
        graph.add(key, image, yawed_view(0.2 * key, 0.002 * key), never, tracked_from=key - 1 if key else None)
    assert [n.key for n in graph.nodes] == list(range(7, 12))
    # the trimmed keyframes keep the pose they left with (poses only: 128 bytes each, no image)
    assert sorted(graph.retired) == list(range(7)) and sorted(graph.final_poses()) == list(range(12))
    for key in range(12):
        np.testing.assert_array_equal(graph.final_poses()[key], yawed_view(0.2 * key, 0.002 * key))
    assert graph.nbytes == 5 * 160 * 120 * 5  # uint8 colour + uint16 depth per pixel
    assert all(e.source >= 7 and e.target >= 7 for e in graph.edges) and len(graph.edges) == 4
    assert sum(n.live is not None for n in graph.nodes) == 1  # only the newest keeps its Open3D image


def test_a_stored_keyframe_gives_back_its_image(room):
    rgb, depth = room.render(yawed_view(5.0))
    depth = depth.astype(np.float32)
    depth[10:20, 10:20] = np.nan
    stored = StoredImage.of(wrap(rgb, depth, K))
    again = stored.image()
    assert np.array_equal(again.rgb, rgb)
    both = np.isfinite(depth)
    assert np.array_equal(np.isfinite(again.depth), both)
    assert np.abs(again.depth[both] - depth[both]).max() <= 1e-4 + 1e-6  # half a 0.2 mm step, plus float32 rounding


def test_rebuilt_keyframes_are_reused_within_a_bound_and_change_nothing(room, monkeypatch):
    """Keyframes seen back and forth: every new one looks for loops among the same earlier ones."""
    views = [yawed_view(yaw, 0.01 * i) for i, yaw in enumerate((0.0, 6.0, 1.0, 7.0, 2.0, 8.0, 3.0))]
    images = [_image(room, T) for T in views]
    rebuild = StoredImage.image
    count = [0]

    def counted(stored):
        count[0] += 1
        return rebuild(stored)

    monkeypatch.setattr(StoredImage, "image", counted)
    rebuilds = {}
    poses = {}
    for kept in (0, 2):
        graph = KeyframeGraph(GraphSettings(skip_recent=1, window=10, loop_candidates=2, rebuilt_kept=kept))
        count[0] = 0
        poses[kept] = [graph.add(key, image, _drifted(T, 0.002 * key, 0.1 * key), _register,
                                 tracked_from=key - 1 if key else None).tobytes()
                       for key, (T, image) in enumerate(zip(views, images))]
        assert len(graph.rebuilt) <= kept
        rebuilds[kept] = count[0]
    assert poses[2] == poses[0]  # a kept rebuild is the same bytes as a fresh one
    assert graph.loops > 0 and rebuilds[2] < rebuilds[0]
    key = next(iter(graph.rebuilt))
    graph.replace_image(key, images[0])  # its stored image changed: the kept rebuild is stale
    assert key not in graph.rebuilt
