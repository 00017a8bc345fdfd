"""Replay: channels, data-time log times, determinism, provenance metadata, interruption, bad input."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from data_schemas import topics as T
from data_schemas.json_messages import decode_object_states
from data_schemas.messages import decode_frame_transforms, decode_pose, stamp_ns
from data_schemas.reader import McapFile
from replay_testkit import (PERIOD_NS, PLANTED_OFFSET, T0_NS, ScriptedPipeline, gt_pose, make_input,
                            replay_to)
from scenevggt.cli import main
from scenevggt.config import PipelineConfig
from scenevggt.replay.runner import incomplete_path


@pytest.fixture
def recording(tmp_path):
    return make_input(tmp_path / "in.mcap", frames=10)


def _deterministic_messages(path):
    f = McapFile(path)
    return [(m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.schema_name, m.raw)
            for m in f.messages() if T.TOPICS[m.topic].deterministic]


def test_replay_writes_every_channel_at_data_times(recording, tmp_path, assert_valid_mcap):
    out = tmp_path / "out.mcap"
    summary = replay_to(recording, out)
    assert summary.complete and summary.output == out and summary.frames_processed == 10 and summary.blocks == 3
    assert_valid_mcap(out)
    f = McapFile(out)
    schemas = {c.topic: c.schema_name for c in f.channels()}
    for topic in (T.TF, T.POSE_RAW, T.POSE_SMOOTHED, T.OUT_INSTANCE_IMAGE, T.MAP_POINTS, T.OBJECTS_SCENE,
                  T.OBJECT_STATES, T.CHANGE_EVENTS, T.SEATS, T.DIAGNOSTICS):
        assert schemas[topic] == T.spec_for(topic).schema
    frame_times = [T0_NS + i * PERIOD_NS for i in range(10)]
    block_times = [frame_times[3], frame_times[7], frame_times[9]]
    by_topic = {}
    for m in f.messages():
        by_topic.setdefault(m.topic, []).append(m)
    for topic in (T.TF, T.POSE_RAW, T.POSE_SMOOTHED, T.OUT_INSTANCE_IMAGE):
        assert [m.log_time_ns for m in by_topic[topic]] == frame_times
    for topic in (T.MAP_POINTS, T.OBJECTS_SCENE, T.OBJECT_STATES, T.CHANGE_EVENTS, T.SEATS, T.DIAGNOSTICS):
        assert [m.log_time_ns for m in by_topic[topic]] == block_times
    for i, m in enumerate(by_topic[T.POSE_RAW]):  # GT + planted offset, stamped with the frame time
        expected = gt_pose(i)
        expected[:3, 3] += PLANTED_OFFSET
        np.testing.assert_allclose(decode_pose(m.message), expected, atol=1e-9)
        assert stamp_ns(m.message) == frame_times[i] and m.message.frame_id == T.WORLD_FRAME
    parent, child, T_wc = decode_frame_transforms(by_topic[T.TF][2].message)[0]
    assert (parent, child) == (T.WORLD_FRAME, T.CAMERA_FRAME)
    np.testing.assert_allclose(T_wc, decode_pose(by_topic[T.POSE_RAW][2].message), atol=1e-12)
    states = decode_object_states(by_topic[T.OBJECT_STATES][2].message)
    assert {o.object_id: o.state for o in states} == {1: "RECENT", 2: "REMOVED", 3: "RECENT"}
    # in file order, each frame's transform comes before the data that uses it
    order = [(m.topic, m.log_time_ns) for m in f.messages()]
    for t in frame_times:
        assert order.index((T.TF, t)) < order.index((T.POSE_RAW, t)) < order.index((T.OUT_INSTANCE_IMAGE, t))
    assert dict(next(c for c in f.channels() if c.topic == T.DIAGNOSTICS).metadata)["deterministic"] == "false"


def test_two_replays_are_identical_apart_from_diagnostics(recording, tmp_path):
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    replay_to(recording, a, with_input=True)
    replay_to(recording, b, with_input=True)
    ma, mb = _deterministic_messages(a), _deterministic_messages(b)
    assert len(ma) > 60 and ma == mb
    ca = [(c.topic, c.schema_name, c.schema_encoding, c.message_encoding, c.metadata, c.message_count)
          for c in McapFile(a).channels()]
    cb = [(c.topic, c.schema_name, c.schema_encoding, c.message_encoding, c.metadata, c.message_count)
          for c in McapFile(b).channels()]
    assert ca == cb
    assert McapFile(a).metadata() == McapFile(b).metadata()


def test_metadata_says_how_the_output_was_made(recording, tmp_path):
    out = tmp_path / "out.mcap"
    replay_to(recording, out, block_size=5)
    meta = McapFile(out).metadata()[T.REPLAY_METADATA]
    assert meta["complete"] == "true" and meta["frames_processed"] == "10" and meta["blocks"] == "2"
    assert meta["input_sha256"] == hashlib.sha256(recording.read_bytes()).hexdigest()
    assert meta["weights_sha256"] == ScriptedPipeline.weights_digest
    config = PipelineConfig.from_dict(json.loads(meta["config"]))
    assert config.geometry.block_size == 5 and config.threads == 1
    assert meta["code_version"].startswith("0.") and meta["git_commit"]
    assert meta["pipeline"].endswith(":ScriptedPipeline")
    assert json.loads(meta["input_recording"])["sequence"] == "replay_testkit"


def test_interrupted_replay_leaves_no_file_at_target(recording, tmp_path, assert_valid_mcap):
    out = tmp_path / "out.mcap"
    summary = replay_to(recording, out, pipeline=ScriptedPipeline(4, interrupt_at=5))
    assert not summary.complete and summary.frames_processed == 5
    assert not out.exists()
    partial = incomplete_path(out)
    assert summary.output == partial and partial.exists()
    assert_valid_mcap(partial)
    f = McapFile(partial)
    meta = f.metadata()[T.REPLAY_METADATA]
    assert meta["complete"] == "false" and meta["frames_processed"] == "5" and meta["blocks"] == "1"
    assert len(list(f.messages([T.POSE_RAW]))) == 4  # the one finished block
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_cli_interrupt_returns_130(recording, tmp_path, capsys):
    out = tmp_path / "out.mcap"
    rc = main(["replay", str(recording), "-o", str(out), "--no-progress", "--block-size", "4",
               "--pipeline", "replay_testkit:make_pipeline_interrupting"])
    assert rc == 130 and not out.exists() and incomplete_path(out).exists()
    assert "complete=false" in capsys.readouterr().err


def test_cli_replay_with_flags(recording, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("seed = 3\n[geometry]\nblock_size = 2\n")
    out = tmp_path / "out.mcap"
    rc = main(["replay", str(recording), "-o", str(out), "--no-progress", "--config", str(cfg), "--set",
               "geometry.keyframes=2", "--pipeline", "replay_testkit:make_pipeline", "--no-output", "instances",
               "--no-output", "diagnostics"])
    assert rc == 0 and "10 frames, 5 blocks" in capsys.readouterr().out
    f = McapFile(out)
    assert T.OUT_INSTANCE_IMAGE not in f.topics() and T.DIAGNOSTICS not in f.topics()
    config = json.loads(f.metadata()[T.REPLAY_METADATA]["config"])
    assert (config["seed"], config["geometry"]["block_size"], config["geometry"]["keyframes"]) == (3, 2, 2)
    assert main(["replay", str(recording), "-o", str(out), "--pipeline", "replay_testkit:make_pipeline"]) == 2
    assert "already exists" in capsys.readouterr().err


def test_start_end_every_select_frames(recording, tmp_path):
    out = tmp_path / "out.mcap"
    from scenevggt.replay import parse_time_bound

    replay_to(recording, out, start=parse_time_bound("0.05"), end=parse_time_bound("0.25"), every=2)
    times = [m.log_time_ns for m in McapFile(out).messages([T.POSE_RAW])]
    # frames 2..7 lie in [0.05 s, 0.25 s); every 2nd of them
    assert times == [T0_NS + i * PERIOD_NS for i in (2, 4, 6)]
    out2 = tmp_path / "abs.mcap"
    replay_to(recording, out2, start=parse_time_bound(f"@{T0_NS + 8 * PERIOD_NS}ns"))
    assert [m.log_time_ns for m in McapFile(out2).messages([T.POSE_RAW])] == [T0_NS + 8 * PERIOD_NS,
                                                                              T0_NS + 9 * PERIOD_NS]


def test_with_input_copies_colour_and_calibration(recording, tmp_path, assert_valid_mcap):
    out = tmp_path / "out.mcap"
    replay_to(recording, out, with_input=True)
    assert_valid_mcap(out)
    f = McapFile(out)
    src = {m.log_time_ns: m.message.data for m in McapFile(recording).messages([T.COLOR_IMAGE])}
    copied = list(f.messages([T.COLOR_IMAGE]))
    assert {m.log_time_ns: m.message.data for m in copied} == src
    assert all(m.message.frame_id == T.CAMERA_FRAME for m in copied)
    assert len(list(f.messages([T.COLOR_CALIBRATION]))) == 1


@pytest.mark.parametrize("kind", ["not_mcap", "no_colour", "no_calibration", "truncated"])
def test_bad_input_gives_clear_error(tmp_path, kind, capsys):
    path = tmp_path / "bad.mcap"
    if kind == "not_mcap":
        path.write_text("hello, not an mcap\n")
        expected = "not an MCAP"
    elif kind == "no_colour":
        make_input(path, frames=3, with_color=False)
        expected = "no colour channel"
    elif kind == "no_calibration":
        make_input(path, frames=3, with_calibration=False)
        expected = "no calibration channel"
    else:
        make_input(tmp_path / "good.mcap", frames=6)
        data = (tmp_path / "good.mcap").read_bytes()
        path.write_bytes(data[: len(data) * 2 // 3])
        expected = "truncated"
    out = tmp_path / "out.mcap"
    rc = main(["replay", str(path), "-o", str(out), "--no-progress", "--pipeline", "replay_testkit:make_pipeline"])
    err = capsys.readouterr().err
    assert rc == 2 and expected in err and str(path) in err
    assert not out.exists() and not incomplete_path(out).exists()
