"""demo checks every option before the long work, leaves nothing behind when it fails; one output-folder rule."""

from __future__ import annotations

import sys
import time

import pytest

from replay_testkit import make_input
from scenevggt.cli import main


def _one_error_line(capsys) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


@pytest.mark.parametrize("argv, message", [
    (["--segmenter", "yolo"], "segmenter 'yolo' needs the optional extra: pip install 'scenevggt[yolo]'"),
    (["--backend", "vggt"], "--backend vggt needs --weights PATH"),
    (["--backend", "vggt", "--weights", "no_such_weights.safetensors", "--device", "cpu"], "no_such_weights"),
])
def test_bad_demo_options_fail_before_rendering_and_leave_nothing(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # as on a machine without the [yolo] extra
    monkeypatch.chdir(tmp_path)
    started = time.perf_counter()
    assert main(["demo", "-o", "demo.mcap", "--frames", "300", *argv]) == 2
    assert time.perf_counter() - started < 20  # rendering 300 frames first took ~65 s
    line = _one_error_line(capsys)
    assert line.startswith("scenevggt demo: error: ") and message in line
    assert list(tmp_path.iterdir()) == []  # no demo.input.mcap to block the rerun


@pytest.mark.parametrize("command", ["demo", "replay", "convert", "synth"])
def test_a_missing_output_folder_is_refused_by_every_command(tmp_path, capsys, fixtures_dir, command):
    out = tmp_path / "missing" / "out.mcap"
    argv = {"demo": ["demo", "-o", str(out), "--frames", "20", "--width", "64", "--height", "48"],
            "replay": ["replay", str(make_input(tmp_path / "in.mcap", frames=4)), "-o", str(out)],
            "convert": ["convert", "tum", str(fixtures_dir / "tum_fr1_xyz_frames"), "-o", str(out)],
            "synth": ["synth", "-o", str(out), "--frames", "5"]}[command]
    capsys.readouterr()
    assert main(argv) == 2
    line = _one_error_line(capsys)
    assert f"output folder {out.parent} does not exist" in line, line
    assert not out.parent.exists()
