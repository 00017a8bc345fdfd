"""`recover`: a killed recorder's .partial, truncation at every kind of place, damaged chunks, bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.reader import McapFile
from recorders.encoding import ColorCodec
from recorders.errors import RecoveryError
from recorders.recorder import RecordOptions, record
from recorders.recover import recover
from recorders.session import partial_path_for
from recorders.synthetic_source import SyntheticSource
from scenevggt.cli import main as cli_main

REPO = Path(__file__).resolve().parents[1]
PERIOD_NS = int(round(1e9 / 30))


def make_session(path: Path, frames: int = 40, flush_every: int = 5) -> Path:
    """A finished synthetic RGB-D session whose chunks hold `flush_every` frames each."""
    src = SyntheticSource(48, 32, frames=frames)
    options = RecordOptions(output=path, codec=ColorCodec("png"), status=False, flush_interval_s=1e9)
    state = {"n": 0}
    import recorders.session as session_mod

    orig = session_mod.SessionWriter.write

    def write(self, frame):  # deterministic chunking: a flush every `flush_every` frames
        orig(self, frame)
        state["n"] += 1
        if state["n"] % flush_every == 0:
            self.flush_if_due(force=True)

    session_mod.SessionWriter.write = write
    try:
        record(src, options)
    finally:
        session_mod.SessionWriter.write = orig
    return path


def stamps(path: Path, topic: str = T.COLOR_IMAGE) -> list[int]:
    return [m.log_time_ns for m in McapFile(path).messages([topic])]


def test_truncated_session_keeps_every_complete_chunk(tmp_path, assert_valid_mcap):
    full = make_session(tmp_path / "full.mcap")
    data = full.read_bytes()
    fixed_sizes = []
    for cut in (0.3, 0.55, 0.8):
        broken = tmp_path / f"cut{cut}.mcap"
        broken.write_bytes(data[: int(len(data) * cut)])
        out = tmp_path / f"fixed{cut}.mcap"
        report = recover(broken, out)
        if cut == 0.55:
            assert_valid_mcap(out)
        got = stamps(out)
        n = len(got)
        # a prefix of the original frames, in whole chunks of 5 frames, colour and depth both
        assert got == [k * PERIOD_NS for k in range(n)] and n % 5 == 0 and 0 < n < 40
        assert stamps(out, T.DEPTH_IMAGE) == got
        assert report.messages[T.COLOR_IMAGE] == n and report.messages[T.COLOR_CALIBRATION] == 1
        assert report.last_good_time_ns == got[-1] and not report.complete
        assert report.bytes_total == len(broken.read_bytes())
        assert 0 < report.bytes_discarded < report.bytes_total
        frames = list(FrameSource(out))  # replay-readable: calibration, depth association, pixels
        ref = SyntheticSource(48, 32, frames=n)
        for f in frames:
            c = ref.read()
            assert np.array_equal(f.rgb, c.rgb)
        meta = McapFile(out).metadata()
        assert meta[T.RECORDER_METADATA]["device"] == "synthetic 48x32"  # written ahead of the frames, kept
        rec = meta[T.RECOVERY_METADATA]
        assert json.loads(rec["messages_per_topic"])[T.COLOR_IMAGE] == n and rec["input_complete"] == "false"
        fixed_sizes.append(n)
    assert fixed_sizes == sorted(fixed_sizes) and len(set(fixed_sizes)) == 3


def test_damaged_chunk_in_the_middle_is_skipped(tmp_path):
    full = make_session(tmp_path / "full.mcap")
    data = bytearray(full.read_bytes())
    # find the third chunk's payload and flip bytes inside it; its CRC then fails
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    chunks = []
    with open(full, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                chunks.append(rec)
    target = bytes(chunks[2].data)
    at = data.find(target)
    assert at > 0
    data[at + len(target) // 2] ^= 0xFF
    broken = tmp_path / "damaged.mcap"
    broken.write_bytes(bytes(data))
    out = tmp_path / "fixed.mcap"
    report = recover(broken, out)
    assert McapFile(out).has_summary
    assert report.chunks_discarded == 1 and report.complete
    got = stamps(out)
    assert len(got) == 35  # 8 chunks of 5 frames, one lost
    missing = sorted(set(k * PERIOD_NS for k in range(40)) - set(got))
    assert len(missing) == 5 and missing == [missing[0] + k * PERIOD_NS for k in range(5)]


def test_complete_file_round_trips(tmp_path):
    full = make_session(tmp_path / "full.mcap")
    out = tmp_path / "same.mcap"
    report = recover(full, out)
    assert report.complete and report.bytes_discarded == 0 and report.chunks_discarded == 0
    a = [(m.topic, m.log_time_ns, m.sequence, m.raw) for m in McapFile(full).messages()]
    b = [(m.topic, m.log_time_ns, m.sequence, m.raw) for m in McapFile(out).messages()]
    assert a == b
    meta = McapFile(out).metadata()
    assert meta[T.RECORDER_STATS_METADATA]["frames"] == "40"


def test_bad_inputs(tmp_path, capsys):
    with pytest.raises(RecoveryError, match="no such file"):
        recover(tmp_path / "missing.mcap", tmp_path / "o.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap at all")
    assert cli_main(["recover", str(junk), "-o", str(tmp_path / "o.mcap")]) == 2
    assert "junk.mcap: not an MCAP file" in capsys.readouterr().err
    full = make_session(tmp_path / "full.mcap")
    header_only = tmp_path / "header.mcap"
    header_only.write_bytes(full.read_bytes()[:60])
    with pytest.raises(RecoveryError, match="no complete chunk"):
        recover(header_only, tmp_path / "o.mcap")
    assert not (tmp_path / "o.mcap").exists()
    exists = tmp_path / "exists.mcap"
    exists.write_bytes(b"x")
    assert cli_main(["recover", str(full), "-o", str(exists)]) == 2
    assert "already exists" in capsys.readouterr().err and exists.read_bytes() == b"x"


def test_info_advice_on_a_truncated_file_works_as_printed(tmp_path, capsys):
    """info says `scenevggt recover FILE`; that exact command rebuilds FILE.recovered.mcap, reporting on stdout."""
    import shlex

    full = make_session(tmp_path / "cut.mcap")
    full.write_bytes(full.read_bytes()[: len(full.read_bytes()) * 2 // 3])
    assert cli_main(["info", str(full)]) == 0
    advice = next(line for line in capsys.readouterr().out.splitlines() if "scenevggt recover" in line)
    command = shlex.split(advice.split("`")[1])
    assert command[:2] == ["scenevggt", "recover"]
    assert cli_main(command[1:]) == 0
    captured = capsys.readouterr()
    fixed = tmp_path / "cut.recovered.mcap"
    assert str(fixed) in captured.out and captured.err == ""
    assert len(list(McapFile(fixed).messages())) > 0
    assert cli_main(command[1:]) == 2  # a second run refuses to overwrite without --force
    assert "already exists" in capsys.readouterr().err


def test_kill_9_mid_recording_then_recover(tmp_path, assert_valid_mcap):
    """A recorder killed with SIGKILL leaves SESSION.mcap.partial; recover keeps every flushed frame."""
    out = tmp_path / "session.mcap"
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "scenevggt", "record", "synthetic:96x72", "--fps", "30",
                             "-o", str(out)], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    flushed = 0
    deadline = time.monotonic() + 40
    try:
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break
            if "flushed=" in line:
                flushed = int(line.split("flushed=")[1].split()[0])
                if flushed >= 40:
                    break
        assert flushed >= 40, "recorder did not get going"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()
        proc.stdout.close()
    partial = partial_path_for(out)
    assert proc.returncode == -signal.SIGKILL
    assert partial.is_file() and not out.exists()
    f = McapFile(partial)
    assert f.truncated and not f.has_summary
    assert cli_main(["recover", str(partial)]) == 0  # default output: the .partial's name minus the suffix
    assert_valid_mcap(out)
    got = stamps(out)
    # everything up to the last flush the recorder reported is there, in order, with no gaps
    assert len(got) >= flushed
    assert got == [k * PERIOD_NS for k in range(len(got))]
    assert stamps(out, T.DEPTH_IMAGE) == got
    meta = McapFile(out).metadata()
    assert meta[T.RECORDING_METADATA]["source_format"] == "live"
    assert meta[T.RECOVERY_METADATA]["input_complete"] == "false"
    assert len(list(FrameSource(out))) == len(got)
