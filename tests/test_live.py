"""Live mode: the pipeline on a stream while recording it; skips by keep-newest; reproducible by replay."""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np
import pytest

from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.reader import McapFile
from recorders.encoding import ColorCodec
from recorders.live import SKIP_POLICY, read_skip_list, replay_with_skips, run_live
from recorders.live_output import BlockResultFile
from recorders.opencv_source import OpenCVSource
from recorders.recorder import RecordOptions
from recorders.synthetic_source import SyntheticSource
from scenevggt.cli import main as cli_main
from scenevggt.block_types import BlockResult, FramePose
from test_record import make_video


def fingerprint(f) -> bytes:
    """Every field a pipeline could look at; NaN depth hashed as a fixed value."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(f.rgb).tobytes())
    if f.depth is not None:
        h.update(np.nan_to_num(f.depth, nan=-1.0).astype(np.float32).tobytes())
    h.update(repr((f.index, f.timestamp_ns, f.depth_timestamp_ns, f.intrinsics, f.depth_intrinsics,
                   f.gt_T_world_camera, f.instance_ids, f.instance_classes)).encode())
    return h.digest()


class FingerprintPipeline:
    """Deterministic stand-in whose output changes if any input field changes; `delay_s` per frame makes it
    slower than the camera, so live mode has to skip."""

    def __init__(self, block_size: int = 3, delay_s: float = 0.0) -> None:
        self.block_size, self.delay_s = block_size, delay_s
        self.buffer, self.block, self.seen = [], 0, []

    def push(self, frame):
        if self.delay_s:
            time.sleep(self.delay_s)
        self.seen.append(frame)
        self.buffer.append(frame)
        return self._emit() if len(self.buffer) == self.block_size else None

    def finish(self):
        return self._emit() if self.buffer else None

    def _emit(self) -> BlockResult:
        frames, self.buffer = self.buffer, []
        poses, points = [], []
        for f in frames:
            digest = np.frombuffer(fingerprint(f), dtype=np.uint8)
            T_ = np.eye(4)
            T_[:3, 3] = [f.index * 0.1, float(f.rgb.mean()) / 255.0,
                         float(np.nanmean(f.depth)) if f.depth is not None else 0.0]
            poses.append(FramePose(f.index, f.timestamp_ns, T_, T_.copy()))
            points.append(digest[:30].reshape(10, 3))
        pts = np.concatenate(points)
        result = BlockResult(self.block, frames[-1].timestamp_ns, poses, pts.astype(np.float32), pts.copy(),
                             poses[-1].T_world_camera_raw, diagnostics={"wall": time.perf_counter()})
        self.block += 1
        return result


def make_slow_pipeline(config):
    return FingerprintPipeline(config.geometry.block_size, delay_s=0.06)


def make_fast_pipeline(config):
    return FingerprintPipeline(config.geometry.block_size)


def outputs(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every deterministic output channel (diagnostics carry wall-clock numbers)."""
    out: dict[str, list] = {}
    for m in McapFile(path).messages():
        if m.topic != T.DIAGNOSTICS:
            out.setdefault(m.topic, []).append((m.log_time_ns, m.raw))
    return out


def live_to(source, session: Path | None, out: Path, pipeline, **record_kw):
    record = RecordOptions(output=session, status=False, **record_kw) if session else None
    with BlockResultFile(out, {"mode": "live"}) as sink:
        report = run_live(source, pipeline, sink.write, record=record, status=False)
    return report


def reproduce_to(session: Path, out: Path, pipeline, skips=None) -> int:
    with BlockResultFile(out, {"mode": "live"}) as sink:
        return replay_with_skips(session, pipeline, sink.write, skips)


def test_live_on_paced_video_skips_and_replay_with_skips_reproduces(tmp_path, assert_valid_mcap):
    video = tmp_path / "clip.avi"
    make_video(video, 60, size=(64, 48))
    session, out, again = tmp_path / "session.mcap", tmp_path / "live.mcap", tmp_path / "again.mcap"
    slow = FingerprintPipeline(delay_s=0.06)  # ~16 fps against a 50 fps camera
    report = live_to(OpenCVSource(str(video), fps=50), session, out, slow)
    assert report.record.frames == 60 and report.record.dropped == 0
    assert 0 < len(report.skipped_ns) < 60 and report.processed + len(report.skipped_ns) == 60
    assert [f.index for f in slow.seen] == sorted(set(range(60)) - set(report.skipped_indices))
    assert slow.seen[-1].index == 59  # the newest frame is never the one skipped at the end
    assert_valid_mcap(out)
    meta = McapFile(session).metadata()[T.LIVE_METADATA]
    assert meta["skip_policy"] == SKIP_POLICY and int(meta["skipped_frames"]) == len(report.skipped_ns)
    assert read_skip_list(session) == set(report.skipped_ns)
    fed = reproduce_to(session, again, FingerprintPipeline())
    assert fed == report.processed
    live_out, replay_out = outputs(out), outputs(again)
    assert live_out == replay_out and len(live_out[T.POSE_RAW]) == report.processed
    # the skip list matters: replaying every frame gives a different output
    every = tmp_path / "every.mcap"
    reproduce_to(session, every, FingerprintPipeline(), skips=set())
    assert outputs(every) != live_out


def test_live_on_unpaced_file_processes_every_frame_like_replay(tmp_path):
    """A file read as fast as possible is not real time: no skips, and the project's replay agrees."""
    from scenevggt.config import PipelineConfig
    from scenevggt.replay import ReplayOptions, replay

    video = tmp_path / "clip.avi"
    make_video(video, 20, size=(64, 48))
    session, out, replayed = tmp_path / "s.mcap", tmp_path / "live.mcap", tmp_path / "replayed.mcap"
    report = live_to(OpenCVSource(str(video)), session, out, FingerprintPipeline(delay_s=0.01),
                     codec=ColorCodec("jpeg", 80))
    assert report.processed == 20 and report.skipped_ns == []
    replay(session, replayed, PipelineConfig(), ReplayOptions(progress=False), pipeline=FingerprintPipeline())
    assert outputs(out) == outputs(replayed)


def test_live_frames_equal_what_a_replay_of_the_session_reads(tmp_path):
    """RGB-D: the pipeline sees stored-then-decoded colour, depth in stored units, calibration intrinsics."""
    session, out = tmp_path / "rgbd.mcap", tmp_path / "o.mcap"
    p = FingerprintPipeline()
    live_to(SyntheticSource(40, 30, frames=9, start_time_ns=123_000_000_000), session, out, p)
    replayed = list(FrameSource(session))
    assert len(replayed) == len(p.seen) == 9
    for a, b in zip(p.seen, replayed):
        assert fingerprint(a) == fingerprint(b)
        assert a.depth is not None and np.isnan(a.depth).any()  # the sensor's invalid patch stays invalid


def test_live_rgbd_paced_reproduces(tmp_path):
    session, out, again = tmp_path / "rgbd.mcap", tmp_path / "o.mcap", tmp_path / "a.mcap"
    report = live_to(SyntheticSource(48, 36, fps=80, frames=50), session, out, FingerprintPipeline(delay_s=0.03),
                     codec=ColorCodec("png"))
    assert report.skipped_ns and report.record.depth_frames == 50
    reproduce_to(session, again, FingerprintPipeline())
    assert outputs(out) == outputs(again)


def test_live_cli_then_reproduce_cli(tmp_path, capsys):
    video = tmp_path / "clip.avi"
    make_video(video, 40, size=(64, 48))
    session, out, again = tmp_path / "s.mcap", tmp_path / "live.mcap", tmp_path / "again.mcap"
    assert cli_main(["live", str(video), "--fps", "50", "--record", str(session), "-o", str(out), "--quiet",
                     "--block-size", "4", "--pipeline", "test_live:make_slow_pipeline"]) == 0
    err = capsys.readouterr().err
    assert "live: pipeline processed" in err and "recorded 40 frames" in err
    skipped = int(McapFile(session).metadata()[T.LIVE_METADATA]["skipped_frames"])
    assert skipped > 0 and f"skipped {skipped}" in err
    assert cli_main(["live", "--reproduce", str(session), "-o", str(again), "--block-size", "4",
                     "--pipeline", "test_live:make_fast_pipeline"]) == 0
    assert f"({skipped} skipped as recorded)" in capsys.readouterr().err
    assert outputs(out) == outputs(again)
    a, b = McapFile(out).metadata()[T.REPLAY_METADATA], McapFile(again).metadata()[T.REPLAY_METADATA]
    assert (a["mode"], b["mode"]) == ("live", "reproduce")
    assert json.loads(a["config"]) == json.loads(b["config"])


def test_live_cli_errors(tmp_path, capsys):
    plain = tmp_path / "plain.mcap"
    from recorders.recorder import record

    record(SyntheticSource(16, 12, frames=3), RecordOptions(output=plain, status=False))
    assert cli_main(["live", "--reproduce", str(plain), "-o", str(tmp_path / "o.mcap"),
                     "--pipeline", "test_live:make_fast_pipeline"]) == 2
    assert "no 'live' metadata" in capsys.readouterr().err
    assert cli_main(["live", "-o", str(tmp_path / "o.mcap")]) == 2
    assert "either SOURCE" in capsys.readouterr().err
    assert not (tmp_path / "o.mcap").exists()


class Exploding(FingerprintPipeline):
    def push(self, frame):
        if len(self.seen) == 4:
            raise RuntimeError("pipeline bug")
        return super().push(frame)


def test_pipeline_failure_keeps_the_recording(tmp_path):
    session, out = tmp_path / "s.mcap", tmp_path / "o.mcap"
    with pytest.raises(RuntimeError, match="pipeline bug"):
        live_to(SyntheticSource(16, 12, frames=200), session, out, Exploding())
    assert not out.exists()  # no half output at the target
    assert session.is_file() and McapFile(session).has_summary  # but the input that triggered it is safe
    assert McapFile(session).metadata()[T.RECORDER_STATS_METADATA]["end_reason"] == "pipeline failed"


def test_source_failure_in_live_mode_ends_cleanly(tmp_path):
    session, out = tmp_path / "s.mcap", tmp_path / "o.mcap"
    report = live_to(SyntheticSource(16, 12, fail_after=5), session, out, FingerprintPipeline())
    assert report.end_reason == "source failed" and "disappeared" in report.failure
    assert report.processed == 5 and out.is_file() and session.is_file()
    assert len(outputs(out)[T.POSE_RAW]) == 5
