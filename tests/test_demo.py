"""`scenevggt demo`: synthetic scene -> replay -> evaluation, end to end on the CPU."""

from __future__ import annotations

import re

from data_schemas import topics as T
from data_schemas.reader import McapFile
from scenevggt.cli import main


def test_demo_end_to_end(tmp_path, capsys, assert_valid_mcap):
    """On the ideal scene (the 1 cm bound is for perfect input; the 90-frame story turns at ~170 deg/s)."""
    out = tmp_path / "demo.mcap"
    rc = main(["demo", "-o", str(out), "--frames", "90", "--width", "320", "--height", "240", "--no-progress",
               "--sensor", "ideal", "--masks", "exact"])
    assert rc == 0
    text = capsys.readouterr().out
    scene = tmp_path / "demo.input.mcap"
    assert out.is_file() and scene.is_file()
    assert_valid_mcap(out)
    topics = McapFile(out).topics()
    for topic in (T.POSE_RAW, T.POSE_SMOOTHED, T.MAP_POINTS, T.OBJECT_STATES):
        assert topic in topics
    se3 = float(re.search(r"ATE \(se3.*RMSE ([0-9.]+) m", text).group(1))
    sim3 = float(re.search(r"ATE \(sim3.*RMSE ([0-9.]+) m", text).group(1))
    assert se3 < 0.006 and sim3 < 0.006, text  # measured 2.2 mm and 2.1 mm (ideal sensor, exact masks)
    smoothed = re.search(r"ATE of the CCMA-smoothed poses \(se3\): RMSE ([0-9.]+) m, RPE ([0-9.]+) mm/frame \(raw ([0-9.]+)\)",
                         text)
    assert smoothed, text
    from scenevggt.eval.evaluate import EvalOptions, evaluate
    expected, _, _ = evaluate(out, scene, EvalOptions(alignment="se3", pose="smoothed"))
    assert abs(float(smoothed.group(1)) - expected["ate_rmse"]) < 1e-6  # the smoothed channel, not the raw one again
    assert float(smoothed.group(2)) < float(smoothed.group(3))  # smoothing takes out frame-to-frame jitter
    final = re.search(r"ATE of the final trajectory \(se3[^)]*\): RMSE ([0-9.]+) m", text)
    assert final, text
    expected, _, _ = evaluate(out, scene, EvalOptions(alignment="se3", pose="final"))
    assert abs(float(final.group(1)) - expected["ate_rmse"]) < 1e-6 and expected["ate_rmse"] < 0.006
    assert "objects:" in text and "90 frames" in text and "sensor ideal, masks exact" in text
    assert re.search(r"free seats: agreement [0-9.]+ .*precision [0-9.]+ \(safety.*recall [0-9.]+ \(usefulness", text)
    assert re.search(r"\d+ free seats? of \d+ known", text) and re.search(r"(free|occupied) chair [0-9.]+ m", text), text
    # A second run refuses to overwrite without --force, and leaves the files alone.
    before = out.stat().st_mtime_ns
    assert main(["demo", "-o", str(out), "--frames", "90", "--no-progress"]) == 2
    assert "exists" in capsys.readouterr().err and out.stat().st_mtime_ns == before


def test_demo_defaults_to_the_realistic_scene():
    import argparse

    from scenevggt.commands import demo

    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    args = parser.parse_args([])
    assert (args.sensor, args.masks) == ("kinect", "noisy")


def test_demo_vggt_needs_weights(capsys):
    assert main(["demo", "--backend", "vggt", "--no-progress"]) == 2
    assert "--weights" in capsys.readouterr().err
