"""Replay reads frames a block ahead and announces each to the pipeline before pushing it; paced replay does not;
the real pipeline's output is the same bytes either way, and its workers stop when the replay ends."""

from __future__ import annotations

import threading

import pytest

from converters.synthetic import SynthConfig, generate_synthetic_mcap
from data_schemas import topics as T
from data_schemas.reader import McapFile
from replay_testkit import ScriptedPipeline, make_input, replay_to
from scenevggt.config import PipelineConfig
from scenevggt.pipeline.scenevggt_pipeline import SceneVGGTPipeline
from scenevggt.replay import ReplayOptions, replay


class AnnouncedPipeline(ScriptedPipeline):
    """Records what was announced and pushed, in order, and on which thread."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.log: list[tuple[str, int]] = []
        self.announce_threads: set[threading.Thread] = set()
        self.closed = 0

    def prefetch(self, frame) -> None:
        self.log.append(("announce", frame.index))
        self.announce_threads.add(threading.current_thread())

    def push(self, frame):
        self.log.append(("push", frame.index))
        return super().push(frame)

    def close(self) -> None:
        self.closed += 1


@pytest.fixture
def recording(tmp_path):
    return make_input(tmp_path / "in.mcap", frames=10)


def test_every_frame_is_announced_in_push_order_before_it_is_pushed(recording, tmp_path):
    pipeline = AnnouncedPipeline(4)
    summary = replay_to(recording, tmp_path / "out.mcap", pipeline=pipeline)
    assert summary.complete and summary.frames_processed == 10
    announced = [i for what, i in pipeline.log if what == "announce"]
    pushed = [i for what, i in pipeline.log if what == "push"]
    assert announced == pushed == sorted(pushed) and len(pushed) == 10
    for i in pushed:
        assert pipeline.log.index(("announce", i)) < pipeline.log.index(("push", i))
    assert pipeline.announce_threads and threading.main_thread() not in pipeline.announce_threads
    assert pipeline.closed == 1


def test_paced_replay_announces_nothing_ahead(recording, tmp_path):
    pipeline = AnnouncedPipeline(4)
    replay_to(recording, tmp_path / "out.mcap", pipeline=pipeline, rate=50.0)
    assert [what for what, _ in pipeline.log] == ["push"] * 10
    assert pipeline.closed == 1


def test_an_interrupted_replay_still_stops_the_reader_and_closes_the_pipeline(recording, tmp_path):
    before = set(threading.enumerate())
    pipeline = AnnouncedPipeline(4, interrupt_at=5)
    summary = replay_to(recording, tmp_path / "out.mcap", pipeline=pipeline)
    assert not summary.complete and pipeline.closed == 1
    assert not [t for t in set(threading.enumerate()) - before if t.name == "read-ahead"]


class WithoutAnnouncements:
    """The real pipeline, with `prefetch` hidden: every frame is tracked when its block is processed."""

    def __init__(self, config: PipelineConfig) -> None:
        self._pipeline = SceneVGGTPipeline(config)
        self.push, self.finish, self.close = self._pipeline.push, self._pipeline.finish, self._pipeline.close
        self.final_trajectory = self._pipeline.final_trajectory


def _deterministic(path):
    return [(m.topic, m.log_time_ns, m.raw) for m in McapFile(path).messages() if T.TOPICS[m.topic].deterministic]


def test_the_rgbd_pipeline_writes_the_same_bytes_with_and_without_tracking_ahead(tmp_path):
    source = tmp_path / "synth.mcap"
    generate_synthetic_mcap(source, SynthConfig(frames=36, width=160, height=120))
    config = PipelineConfig()
    config.threads = 1
    options = ReplayOptions(progress=False)
    before = set(threading.enumerate())
    replay(source, tmp_path / "ahead.mcap", config, options)
    replay(source, tmp_path / "plain.mcap", config, options, pipeline_factory=WithoutAnnouncements)
    ahead, plain = _deterministic(tmp_path / "ahead.mcap"), _deterministic(tmp_path / "plain.mcap")
    assert len([m for m in ahead if m[0] == T.POSE_RAW]) == 36
    assert ahead == plain
    left = [t.name for t in set(threading.enumerate()) - before if t.name.startswith(("rgbd-", "read-ahead"))]
    assert not left  # the replay closed the pipeline: its workers are gone
