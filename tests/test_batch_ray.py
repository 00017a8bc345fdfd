"""The `ray` engine on a local Ray instance (2 CPUs, started here as CI would): outputs equal sequential
replays byte for byte, a killed worker's task is re-run by Ray with the same bytes, and the regression suite
passes on Ray."""

from __future__ import annotations

import json
import os

import pytest
import ray

from replay_testkit import make_input
from scenevggt.cli import main
from test_batch_support import DIE_MARKER_ENV, assert_same_replay, make_synth_inputs, tiny_suite, worker_env



@pytest.fixture(scope="module")
def local_ray(tmp_path_factory):
    """Workers inherit the environment Ray starts with: our import path and where the dying pipeline marks."""
    marker = tmp_path_factory.mktemp("ray-marker") / "died"
    with pytest.MonkeyPatch.context() as mp:
        for key, value in {**worker_env(), DIE_MARKER_ENV: str(marker)}.items():
            mp.setenv(key, value)
        ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
        try:
            yield marker
        finally:
            ray.shutdown()


def test_ray_engine_outputs_equal_sequential_replays(local_ray, tmp_path, capsys):
    inputs = make_synth_inputs(tmp_path / "inputs")
    flags = ["--segmenter", "recorded", "--no-progress"]
    out = tmp_path / "out"
    assert main(["batch", "replay", *map(str, inputs), "-o", str(out), "--engine", "ray", *flags]) == 0
    assert ray.is_initialized()  # a Ray instance the batch did not start is left running
    for path in inputs:
        reference = tmp_path / "seq" / path.name
        reference.parent.mkdir(exist_ok=True)
        assert main(["replay", str(path), "-o", str(reference), *flags]) == 0
        assert_same_replay(reference, out / path.name)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] == 4 and all(r["eval_output"] for r in summary["inputs"])
    assert all(not r["worker"].endswith(f":{os.getpid()}") for r in summary["inputs"])  # in Ray workers


def test_ray_retries_a_task_whose_worker_was_killed(local_ray, tmp_path, capsys):
    folder = tmp_path / "inputs"
    folder.mkdir()
    inputs = [make_input(folder / f"{n}.mcap", frames=9) for n in ("a", "b")]
    scripted = ["--block-size", "4", "--no-progress"]
    out = tmp_path / "out"
    assert main(["batch", "replay", str(folder), "-o", str(out), "--engine", "ray", *scripted,
                 "--pipeline", "test_batch_support:die_once_pipeline"]) == 0
    assert local_ray.exists(), "a Ray worker was killed"
    for path in inputs:
        reference = tmp_path / "seq" / path.name
        reference.parent.mkdir(exist_ok=True)
        assert main(["replay", str(path), "-o", str(reference), *scripted,
                     "--pipeline", "replay_testkit:make_pipeline"]) == 0
        assert_same_replay(reference, out / path.name)


def test_regression_suite_passes_on_ray(local_ray, tmp_path, capsys):
    suite = tiny_suite(tmp_path / "suite")  # the project's own suite runs sequentially in test_regression_suite
    capsys.readouterr()
    assert main(["regress", str(suite), "--engine", "ray", "--work", str(tmp_path / "work")]) == 0
    printed = capsys.readouterr().out
    assert "PASS  tiny:" in printed and "1 recordings: 1 passed, 0 regressed" in printed
    assert (tmp_path / "work" / "tiny.mcap").is_file()
