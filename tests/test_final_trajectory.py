"""The final trajectory: after the run, every frame moves with its keyframe to where the pose graph's last state
put it (loops closed after the frame left correct it too), re-expressed in the world its block was aligned in;
the replay writes it to its own channel, and eval reports it beside the raw poses."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas import topics as T
from data_schemas.messages import decode_pose
from data_schemas.outputs import ViewerChannels
from data_schemas.reader import McapFile
from scenevggt.block_types import RevisedPoses
from scenevggt.config import PipelineConfig
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.pose_log import PoseLog
from scenevggt.geometry.rgbd_backend import RGBDBackend
from scenevggt.pipeline.scenevggt_pipeline import SceneVGGTPipeline
from scenevggt.testing.toy_scene import toy_frames
from scripted_tracking import ScriptedTracker, yaw_pose as _pose


@pytest.fixture(scope="module")
def frames():
    return list(toy_frames(8, 64, 48))


def test_frames_listed_before_a_later_loop_closure_are_revised_with_their_keyframe(frames, monkeypatch):
    backend = RGBDBackend(GeometryConfig())
    backend.tracker.track = ScriptedTracker(backend)  # type: ignore[method-assign]
    monkeypatch.setattr(backend.tracker.graph, "final_poses", lambda: {1: _pose(0.05), 2: _pose(0.04, 8.0)})
    backend.predict(frames[:3])  # no optimisation yet: frames 0-2 leave as tracked
    backend.predict([frames[2]] + frames[3:6])  # frame 3 leaves re-anchored (the closure came within its list)
    backend.close()
    revised = backend.revised_poses()
    assert list(revised.frames) == list(range(6))
    for i in range(3):  # listed as tracked; now with keyframe 1 where the graph put it
        np.testing.assert_allclose(revised.listed[i], _pose(0.01 * i, 2.0 * i), atol=1e-12)
        np.testing.assert_allclose(revised.now[i], _pose(0.05) @ _pose(0.01 * i, 2.0 * i), atol=1e-12)
    # re-anchored when listed (the closure came within its list): nothing left to revise
    np.testing.assert_allclose(revised.listed[3], _pose(0.05) @ _pose(0.03, 6.0), atol=1e-12)
    np.testing.assert_allclose(revised.now[3], revised.listed[3], atol=1e-12)
    for i in (4, 5):  # keyframe 2 did not move
        np.testing.assert_allclose(revised.listed[i], _pose(0.01 * i, 2.0 * i), atol=1e-12)
        np.testing.assert_allclose(revised.now[i], revised.listed[i], atol=1e-12)


class _RevisingBackend:
    """Only what `final_trajectory` asks of a backend."""

    name = "stub"

    def __init__(self, revised: RevisedPoses) -> None:
        self.revised = revised

    def revised_poses(self) -> RevisedPoses:
        return self.revised


def _emitted(pipeline, rows) -> None:
    for index, t, T_ in rows:
        pipeline._emitted.append((index, t), (T_,))


def test_the_pipeline_moves_each_raw_pose_by_its_revision_in_the_blocks_world():
    world = _pose(0.3, 30.0)  # the output world differs from the backend's (the blocks' alignment)
    listed = {i: _pose(0.01 * i, 1.0 * i) for i in range(4)}
    now = {0: listed[0], 1: _pose(0.05) @ listed[1], 2: _pose(-0.02, 3.0) @ listed[2]}  # frame 3: no revision
    revised = RevisedPoses(np.array([2, 0, 1]), np.stack([listed[2], listed[0], listed[1]]),
                           np.stack([now[2], now[0], now[1]]))
    pipeline = SceneVGGTPipeline(PipelineConfig(), backend=_RevisingBackend(revised))  # type: ignore[arg-type]
    stamps = [400, 100, 300, 200]  # emitted out of time order: the trajectory comes back sorted
    _emitted(pipeline, [(i, stamps[i], world @ listed[i]) for i in range(4)])
    final = pipeline.final_trajectory()
    assert [t for t, _ in final] == [100, 200, 300, 400]
    by_time = dict(final)
    for i in range(3):
        np.testing.assert_allclose(by_time[stamps[i]], world @ now[i], atol=1e-12)
    np.testing.assert_allclose(by_time[stamps[3]], world @ listed[3], atol=1e-15)


def test_a_backend_that_revises_nothing_gives_the_raw_poses():
    pipeline = SceneVGGTPipeline(PipelineConfig(), backend=object())  # type: ignore[arg-type]
    _emitted(pipeline, [(0, 10, _pose(0.1)), (1, 20, _pose(0.2, 4.0))])
    final = pipeline.final_trajectory()
    assert [t for t, _ in final] == [10, 20]
    np.testing.assert_array_equal(final[1][1], _pose(0.2, 4.0))


def test_the_pose_log_keeps_rows_exactly_as_it_grows():
    log = PoseLog(ints=2, poses=2)
    rng = np.random.default_rng(0)
    rows = [((i, -i), (_pose(float(rng.normal()), float(rng.normal())), _pose(0.1 * i))) for i in range(600)]
    for ints, poses in rows:  # past its first 256 rows: it grows twice
        log.append(ints, poses)
    assert len(log) == 600 and log.ints().tolist() == [list(ints) for ints, _ in rows]
    np.testing.assert_array_equal(log.poses(0), np.stack([p[0] for _, p in rows]))
    np.testing.assert_array_equal(log.poses(1), np.stack([p[1] for _, p in rows]))


def test_the_final_channels_are_written_after_the_run(tmp_path):
    class _Pose:
        def __init__(self, t, T_):
            self.timestamp_ns, self.T_world_camera_raw, self.T_world_camera_smoothed = t, T_, T_

    viewer = ViewerChannels()
    for i in range(3):
        viewer.frame_messages(_Pose(100 + i, _pose(0.01 * i)), None)
    final = [(100 + i, _pose(0.02 * i, 1.0)) for i in range(3)]
    out = viewer.final_messages(None, final_poses=final)
    poses = [(t, m) for topic, m, t in out if topic == T.POSE_FINAL]
    assert [t for t, _ in poses] == [100, 101, 102]
    for (_, message), (_, expected) in zip(poses, final):
        np.testing.assert_allclose(decode_pose(message), expected, atol=1e-12)
    paths = [(t, m) for topic, m, t in out if topic == T.TRAJECTORY_FINAL]
    assert len(paths) == 1 and paths[0][0] == 102 and len(paths[0][1].poses) == 3
    assert not [m for topic, m, _ in viewer.final_messages(None) if topic in (T.POSE_FINAL, T.TRAJECTORY_FINAL)]


def test_a_replay_writes_one_final_pose_per_frame_and_eval_reports_it(tmp_path):
    from scenevggt.cli import main
    from scenevggt.eval.evaluate import EvalOptions, evaluate

    rec, out = tmp_path / "in.mcap", tmp_path / "out.mcap"
    assert main(["synth", "-o", str(rec), "--frames", "30", "--width", "96", "--height", "72", "--seed", "3"]) == 0
    assert main(["replay", str(rec), "-o", str(out), "--no-progress"]) == 0
    file = McapFile(out)
    raw = [m.log_time_ns for m in file.messages([T.POSE_RAW])]
    final = [(m.log_time_ns, decode_pose(m.message)) for m in file.messages([T.POSE_FINAL])]
    assert [t for t, _ in final] == raw and len(raw) == 30
    assert all(np.all(np.isfinite(T_)) for _, T_ in final)
    assert len(list(file.messages([T.TRAJECTORY_FINAL]))) == 1
    meaning = {ch.topic: ch.metadata.get("meaning", "") for ch in file.channels()}
    assert "pose graph" in meaning[T.POSE_FINAL]
    report, _, _ = evaluate(out, rec, EvalOptions(alignment="se3"))
    assert report["pose_channel"] == "raw" and report["final"]["pairs"] == report["pairs"]
    alone, _, _ = evaluate(out, rec, EvalOptions(alignment="se3", pose="final"))
    assert alone["ate_rmse"] == pytest.approx(report["final"]["ate_rmse"], rel=1e-12)
    assert "final" not in alone
