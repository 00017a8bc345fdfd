"""The rgbd backend tracks announced frames ahead, on its own thread: the same bytes as tracking at predict time,
per-list bookkeeping that does not see the frames ahead, and workers that stop on close."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.rgbd_backend import RGBDBackend
from scenevggt.geometry.rgbd_tracker import TrackedFrame
from scenevggt.testing.toy_scene import toy_frames


@pytest.fixture(scope="module")
def frames():
    out = list(toy_frames(16, 160, 120))
    out[6] = dataclasses.replace(out[6], depth=None, depth_intrinsics=None)  # a colour-only frame
    return out


def _lists(frames):
    return [frames[:8], [frames[5]] + frames[8:16]]  # the second list repeats a keyframe of the first


def _run(frames, announce: bool):
    backend = RGBDBackend(GeometryConfig())
    out = []
    for i, lst in enumerate(_lists(frames)):
        if announce and i == 0:
            for f in frames:  # everything announced up front, in push order
                backend.prefetch(f)
        pred = backend.predict(lst)
        out.append((pred.E_camera_world.tobytes(), pred.depth.tobytes(), pred.depth_conf.tobytes(),
                    dict(backend.status), list(backend.colour_only_frames)))
    backend.close()
    return out


def test_announced_frames_give_the_bytes_of_frames_tracked_at_predict_time(frames):
    ahead, plain = _run(frames, True), _run(frames, False)
    assert ahead == plain
    assert ahead[0][4] == [frames[6].index]  # the colour-only frame is listed in its list
    assert ahead[1][3][frames[5].index] == plain[0][3][frames[5].index]  # the repeated keyframe keeps its status


def test_tracking_runs_on_the_worker_and_starts_when_a_frame_is_announced(frames):
    backend = RGBDBackend(GeometryConfig())
    started = threading.Event()
    threads: list[threading.Thread] = []
    track = backend.tracker.track

    def spy(*args, **kwargs):
        threads.append(threading.current_thread())
        started.set()
        return track(*args, **kwargs)

    backend.tracker.track = spy  # type: ignore[method-assign]
    backend.prefetch(frames[0])
    assert started.wait(10)  # before any predict
    backend.predict(frames[:3])
    assert len(threads) == 3 and threading.main_thread() not in threads
    backend.close()


def test_failures_count_the_listed_frames_only_not_the_ones_tracked_ahead(frames):
    backend = RGBDBackend(GeometryConfig())
    failing = {frames[9].timestamp_ns}

    def scripted(rgb, depth, K, t_colour_ns, t_depth_ns=None, readout_s=0.0):
        if t_colour_ns in failing:
            backend.tracker.failures += 1
            return TrackedFrame(np.eye(4), "failed", 0.0)
        return TrackedFrame(np.eye(4), "tracked", 1.0)

    backend.tracker.track = scripted  # type: ignore[method-assign]
    for f in frames:
        backend.prefetch(f)
    backend.predict(frames[:8])
    assert backend.failures == 0  # frame 9 is tracked (ahead) but not listed yet
    backend.predict(frames[7:12])
    assert backend.failures == 1 and backend.status[frames[9].index] == "failed"
    backend.close()


def test_close_stops_the_workers_and_drops_frames_never_listed(frames):
    backend = RGBDBackend(GeometryConfig())
    workers: set[threading.Thread] = set()
    track = backend.tracker.track

    def spy(*args, **kwargs):
        workers.add(threading.current_thread())
        return track(*args, **kwargs)

    backend.tracker.track = spy  # type: ignore[method-assign]
    for f in frames:
        backend.prefetch(f)
    backend.predict(frames[:4])
    backend.close()
    assert backend._pending == {} and backend._track_worker is None
    assert workers and not any(t.is_alive() for t in workers)
