"""Loop-candidate registrations run side by side on threads: each gives the bytes a lone call gives, and
Open3D's one-thread limit (its reductions' order) holds until the last thread inside it leaves."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import scenevggt.geometry.determinism as determinism
from data_schemas.records import CameraIntrinsics
from scenevggt.geometry.keyframe_graph import _side_by_side
from scenevggt.geometry.rgbd_odometry import register, wrap
from scenevggt.testing.toy_scene import ToyRoom, yawed_view

K = CameraIntrinsics(160, 120, 136.0, 136.0, 79.5, 59.5)



def _register(source, target, guess):
    out = register(source, target, guess)
    return (out.T_source_target if out.ok else None), out.fitness


def test_side_by_side_registrations_equal_lone_ones_byte_for_byte():
    room = ToyRoom(K)
    poses = [yawed_view(0.0, 0.0), yawed_view(4.0, 0.03), yawed_view(-3.0, -0.02), yawed_view(7.0, 0.05)]
    images = []
    for T in poses:
        rgb, depth = room.render(T)
        images.append(wrap(rgb, depth.astype(np.float32), K))
    target, sources = images[0], images[1:]
    guesses = [np.linalg.inv(T) @ poses[0] for T in poses[1:]]
    lone = [_register(s, target, g) for s, g in zip(sources, guesses)]
    for _ in range(3):
        together = _side_by_side(_register, sources, target, guesses)
        assert [f for _, f in together] == [f for _, f in lone]
        assert [T.tobytes() for T, _ in together] == [T.tobytes() for T, _ in lone]
    assert all(T is not None and f > 0.5 for T, f in lone)  # real registrations, not failures


def test_the_one_thread_limit_is_lifted_only_by_the_last_thread_inside(monkeypatch):
    import open3d as o3d

    calls: list[int] = []
    monkeypatch.setattr(o3d.utility, "set_max_threads", calls.append)
    inside, release = threading.Event(), threading.Event()

    def other():
        with determinism.open3d_single_thread():
            inside.set()
            release.wait(10)

    thread = threading.Thread(target=other)
    thread.start()
    assert inside.wait(10)
    with determinism.open3d_single_thread():
        assert calls == [1]  # set once, by the first thread in
    assert calls == [1]  # the other thread is still inside: the limit stays
    release.set()
    thread.join(10)
    assert calls == [1, 0] and determinism._active == 0


def test_the_limit_is_lifted_after_an_error_inside(monkeypatch):
    import open3d as o3d

    calls: list[int] = []
    monkeypatch.setattr(o3d.utility, "set_max_threads", calls.append)
    with pytest.raises(RuntimeError):
        with determinism.open3d_single_thread():
            raise RuntimeError("singular system")
    assert calls == [1, 0] and determinism._active == 0
