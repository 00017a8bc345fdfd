"""Progress bars draw on a terminal only; in a log a command prints its one summary line and no carriage returns."""

from __future__ import annotations

import io
import os
import subprocess
import sys

from conftest import REPO_ROOT
from replay_testkit import make_input
from converters.progress import bars_wanted, progress_bar, progress_enabled, progress_iter, set_progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bars_only_on_a_terminal_and_only_when_wanted(monkeypatch):
    assert progress_enabled()
    assert bars_wanted(stream=Terminal()) and not bars_wanted(stream=io.StringIO())
    assert not bars_wanted(requested=False, stream=Terminal())
    monkeypatch.setenv("SCENEVGGT_NO_PROGRESS", "1")  # the old switch: the environment no longer decides
    assert bars_wanted(stream=Terminal())
    try:
        assert set_progress(False) is True
        assert not bars_wanted(stream=Terminal())
        items = [1, 2]
        monkeypatch.setattr(sys, "stderr", Terminal())
        assert progress_iter(items, 2, "x") is items  # switched off: not even wrapped
    finally:
        assert set_progress(True) is False


def test_demo_switches_bars_off_only_while_it_runs(monkeypatch):
    from scenevggt.cli import main

    seen = []

    def fake_render(*_args, **_kwargs):
        seen.append(progress_enabled())
        raise KeyboardInterrupt  # stop before the long work

    monkeypatch.setattr("converters.synthetic.generate_synthetic_mcap", fake_render)
    for flags, during in ((["--no-progress"], False), ([], True)):
        try:
            main(["demo", "--frames", "2", "--width", "32", "--height", "24", *flags])
        except KeyboardInterrupt:
            pass
        assert seen.pop() is during and progress_enabled()


def test_a_long_job_draws_nothing_into_a_log(monkeypatch):
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    bar = progress_bar(500, "convert")  # 500 frames: the old rule drew a bar into logs from 200 frames on
    for _ in range(500):
        bar.update(1)
    bar.close()
    assert sys.stderr.getvalue() == ""


def test_replay_into_a_log_has_a_summary_and_no_carriage_returns(tmp_path):
    rec = make_input(tmp_path / "in.mcap", frames=6)
    result = subprocess.run([sys.executable, "-m", "scenevggt", "replay", str(rec), "-o", str(tmp_path / "o.mcap")],
                            cwd=REPO_ROOT, env=dict(os.environ), capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr and "\r" not in result.stdout
    assert "replay: 6 frames" in result.stdout and "frames/s" in result.stdout
