"""Faults during each writing command (convert, synth, replay, record): SIGINT, SIGTERM and kill -9.

The promises: nothing at the target but a complete file; whatever is left behind is removed or can be
turned into a file by `scenevggt recover`; `record` loses at most the last second.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from data_schemas import McapFile
from data_schemas.atomic import AtomicOutput
from data_schemas import topics as T
from recorders.session import partial_path_for
from scenevggt.cli import main
from terminal_signals import hear_ctrl_c

REPO = Path(__file__).resolve().parents[1]
TMP = re.compile(r"^\..*\.tmp$")


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(REPO / "tests")]), PYTHONUNBUFFERED="1",
               OMP_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", "scenevggt", *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=hear_ctrl_c)


def _temp_files(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if TMP.match(p.name)]


def _wait_for_temp(proc: subprocess.Popen, folder: Path, min_bytes: int, timeout: float = 60.0) -> None:
    """Until the command's hidden temporary output holds `min_bytes`: it is then mid-write."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"the command ended before it could be interrupted: {proc.communicate()[1][-2000:]}")
        for p in _temp_files(folder):
            try:
                if p.stat().st_size >= min_bytes:
                    return
            except FileNotFoundError:
                pass
        time.sleep(0.01)
    proc.kill()
    pytest.fail("no temporary output appeared")


@pytest.fixture(scope="module")
def long_input(tmp_path_factory) -> Path:
    """A synthetic recording long enough to replay at --rate 1 for several seconds."""
    out = tmp_path_factory.mktemp("fault_in") / "long.mcap"
    assert main(["synth", "-o", str(out), "--frames", "150", "--width", "64", "--height", "48"]) == 0
    return out


def _commands(long_input: Path, fixtures_dir: Path, out: Path) -> dict[str, list[str]]:
    return {
        "synth": ["synth", "-o", str(out), "--frames", "3000", "--width", "160", "--height", "120"],
        "convert": ["convert", "tum", str(fixtures_dir / "tum_fr1_rpy_first90"), "-o", str(out), "--compression",
                    "none"],
        "replay": ["replay", str(long_input), "-o", str(out), "--rate", "1", "--no-progress", "--pipeline",
                   "replay_testkit:make_pipeline"],
    }


@pytest.mark.parametrize("command", ["synth", "convert", "replay"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_interrupted_write(command, sig, long_input, fixtures_dir, tmp_path):
    out = tmp_path / "o.mcap"
    proc = _start(_commands(long_input, fixtures_dir, out)[command], tmp_path)
    try:
        _wait_for_temp(proc, tmp_path, 256 * 1024 if command != "replay" else 0)  # replay's output is small
        if command == "replay":
            time.sleep(1.5)  # into the frame loop (paced at --rate 1: ~5 s in all)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert "Traceback" not in err, err
    assert not out.exists() or McapFile(out).has_summary  # nothing at the target but a complete file
    incomplete = tmp_path / "o.incomplete.mcap"
    left = _temp_files(tmp_path)
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
        for tmp in left:  # what a kill leaves is salvageable, or holds nothing yet
            fixed = tmp_path / "fixed" / f"{tmp.name.strip('.')}.mcap"
            fixed.parent.mkdir(exist_ok=True)
            if main(["recover", str(tmp), "-o", str(fixed)]) == 0:
                assert McapFile(fixed).has_summary and len(McapFile(fixed).scan().topics) > 0
        for target in (out, incomplete):  # the next run to the same target clears what the dead one left
            AtomicOutput(target).discard()
        assert not _temp_files(tmp_path)
        return
    assert proc.returncode == (130 if sig == signal.SIGINT or command == "replay" else 143), err
    assert not left, f"temporary files left: {left}"
    assert not out.exists()
    if command == "replay":  # replay keeps what it did as a complete, flagged file
        f = McapFile(incomplete)
        assert f.has_summary and f.metadata()[T.REPLAY_METADATA]["complete"] == "false"
    else:
        assert not incomplete.exists()


def test_record_kill_9_loses_at_most_one_second(tmp_path):
    out = tmp_path / "session.mcap"
    fps = 30
    proc = _start(["record", "synthetic:64x48", "--fps", str(fps), "-o", str(out)], tmp_path)
    frames = 0
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break
            m = re.search(r"recording: (\d+) frames", line)
            if m:
                frames = int(m.group(1))
                if frames >= 60:
                    break
        assert frames >= 60, "recorder did not get going"
        proc.send_signal(signal.SIGKILL)  # at once, so `frames` is what had been captured
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()
        proc.stdout.close()
    partial = partial_path_for(out)
    assert partial.is_file() and not out.exists()
    assert main(["recover", str(partial), "-o", str(out)]) == 0
    recovered = McapFile(out).scan().topics[T.COLOR_IMAGE].count
    assert frames - recovered <= fps, f"captured {frames}, recovered {recovered}: more than 1 s lost"


def test_failed_start_leaves_no_partial(tmp_path, capsys):
    """A calibration that does not fit the source fails at the first frame; the rerun is not refused."""
    cal = tmp_path / "cam.yaml"
    cal.write_text("image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
                   "  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")
    out = tmp_path / "rec.mcap"
    assert main(["record", "synthetic:16x16", "-o", str(out), "--calibration", str(cal), "--quiet",
                 "--duration", "0.2"]) == 2
    assert "different aspect ratio" in capsys.readouterr().err
    assert not out.exists() and not partial_path_for(out).exists()
    assert main(["record", "synthetic:16x16", "-o", str(out), "--quiet", "--duration", "0.2"]) == 0
    assert McapFile(out).has_summary


FULL_DISK = """
import os, resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG, like a full disk
limit = int(os.environ["FILE_SIZE_LIMIT"])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
from scenevggt.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("command", ["synth-mcap", "synth-tum", "recover", "convert"])
def test_full_disk_is_one_line(command, long_input, fixtures_dir, tmp_path):
    out = tmp_path / ("o" if command == "synth-tum" else "o.mcap")
    argv = {"synth-mcap": ["synth", "-o", str(out), "--frames", "40", "--width", "64", "--height", "48"],
            "synth-tum": ["synth", "--format", "tum", "-o", str(out), "--frames", "40", "--width", "64",
                          "--height", "48"],
            "recover": ["recover", str(long_input), "-o", str(out), "--compression", "none"],
            "convert": ["convert", "tum", str(fixtures_dir / "tum_fr1_rpy_first90"), "-o", str(out)]}[command]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(REPO / "tests")]), OMP_NUM_THREADS="1",
               FILE_SIZE_LIMIT="3000" if command == "synth-tum" else "200000")  # TUM: many small files
    proc = subprocess.run([sys.executable, "-c", FULL_DISK, *argv], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines()  # libpng reports its own failed write on stderr too
             if line.strip() and "%|" not in line and not line.startswith("libpng error")]
    assert len(lines) == 1 and ": error:" in lines[0], proc.stderr
    assert str(out.name) in lines[0]
    assert not out.exists()
    assert not _temp_files(tmp_path)


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".o.mcap.{int(dead.stdout)}.abc123.tmp"
    mine = tmp_path / f".o.mcap.{os.getpid()}.def456.tmp"  # a live writer's: kept
    other = tmp_path / f".other.mcap.{int(dead.stdout)}.x.tmp"  # another target's: kept
    for p in (stale, mine, other):
        p.write_bytes(b"\x89MCAP0\r\n")
    AtomicOutput(tmp_path / "o.mcap").discard()
    assert not stale.exists() and mine.exists() and other.exists()
