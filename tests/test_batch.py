"""batch replay on the local engine with the real pipeline: every output equals a lone `replay` of its input
(diagnostics aside), evaluations and the summary agree with `scenevggt eval`; the regression suite passes on
the local engine."""

from __future__ import annotations

import json
import os

import pytest

from scenevggt.cli import main
from scenevggt.eval.evaluate import EvalOptions, evaluate
from test_batch_support import assert_same_replay, make_synth_inputs, tiny_suite

FLAGS = ["--segmenter", "recorded"]


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    """4 tiny synthetic recordings and their sequential replays (run here, one after another)."""
    root = tmp_path_factory.mktemp("batch")
    inputs = make_synth_inputs(root / "inputs")
    sequential = {}
    for path in inputs:
        out = root / "sequential" / path.name
        out.parent.mkdir(exist_ok=True)
        assert main(["replay", str(path), "-o", str(out), "--no-progress", *FLAGS]) == 0
        sequential[path.stem] = out
    return root, inputs, sequential


def test_local_engine_outputs_equal_sequential_replays(sessions, tmp_path, capsys):
    root, inputs, sequential = sessions
    out = tmp_path / "out"
    assert main(["batch", "replay", str(root / "inputs"), "-o", str(out), "--engine", "local", "--no-progress",
                 *FLAGS]) == 0
    printed = capsys.readouterr().out
    for name, reference in sequential.items():
        assert_same_replay(reference, out / f"{name}.mcap")
        assert f"OK    {name}: 20 frames" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] == 4 and summary["failed"] == 0
    rows = {r["name"]: r for r in summary["inputs"]}
    assert list(rows) == [p.stem for p in inputs]  # input order, whatever the finishing order
    for name, reference in sequential.items():  # the eval file is `scenevggt eval`'s report on the output
        expected, _, _ = evaluate(reference, root / "inputs" / f"{name}.mcap", EvalOptions())
        written = json.loads((out / f"{name}.eval.json").read_text())
        assert written["ate_rmse"] == pytest.approx(expected["ate_rmse"], rel=1e-12)
        assert written["objects"] == expected["objects"]
        assert rows[name]["metrics"]["ate_rmse"] == written["ate_rmse"]
    mean = sum(r["metrics"]["ate_rmse"] for r in rows.values()) / 4
    assert summary["mean"]["ate_rmse"] == pytest.approx(mean, rel=1e-12)
    assert "mean" in printed and "4 inputs: 4 ok, 0 failed" in printed
    assert all(not r["worker"].endswith(f":{os.getpid()}") for r in rows.values())  # in worker processes


def test_regression_suite_passes_on_the_local_engine(tmp_path, capsys):
    suite = tiny_suite(tmp_path / "suite")  # the project's own suite runs sequentially in test_regression_suite
    capsys.readouterr()
    assert main(["regress", str(suite), "--engine", "local", "--work", str(tmp_path / "work")]) == 0
    printed = capsys.readouterr().out
    assert "PASS  tiny:" in printed and "1 recordings: 1 passed, 0 regressed" in printed
    assert "entry  status  summary" in printed  # the one table
