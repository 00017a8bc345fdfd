"""Progress bars draw on a terminal only; in a log a command prints its one summary line and no carriage returns."""

from __future__ import annotations

import io
import os
import subprocess
import sys

from conftest import REPO_ROOT
from replay_testkit import make_input
from converters.progress import bars_wanted, progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bars_only_on_a_terminal_and_only_when_wanted(monkeypatch):
    monkeypatch.delenv("SCENEVGGT_NO_PROGRESS", raising=False)
    assert bars_wanted(stream=Terminal()) and not bars_wanted(stream=io.StringIO())
    assert not bars_wanted(requested=False, stream=Terminal())
    monkeypatch.setenv("SCENEVGGT_NO_PROGRESS", "1")
    assert not bars_wanted(stream=Terminal())


def test_a_long_job_draws_nothing_into_a_log(monkeypatch):
    monkeypatch.delenv("SCENEVGGT_NO_PROGRESS", raising=False)
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    bar = progress_bar(500, "convert")  # 500 frames: the old rule drew a bar into logs from 200 frames on
    for _ in range(500):
        bar.update(1)
    bar.close()
    assert sys.stderr.getvalue() == ""


def test_replay_into_a_log_has_a_summary_and_no_carriage_returns(tmp_path):
    rec = make_input(tmp_path / "in.mcap", frames=6)
    env = {k: v for k, v in os.environ.items() if k != "SCENEVGGT_NO_PROGRESS"}
    result = subprocess.run([sys.executable, "-m", "scenevggt", "replay", str(rec), "-o", str(tmp_path / "o.mcap")],
                            cwd=REPO_ROOT, env=env, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr and "\r" not in result.stdout
    assert "replay: 6 frames" in result.stdout and "frames/s" in result.stdout
