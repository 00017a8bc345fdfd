"""batch replay when things go wrong (scripted pipeline, tiny inputs: fast): a corrupt input fails alone, a
killed worker's task is re-run with the same bytes, --resume skips what is complete, manifests, bad arguments."""

from __future__ import annotations

import json

import pytest

from replay_testkit import make_input
from scenevggt.cli import main
from test_batch_support import DIE_MARKER_ENV, assert_same_replay

SCRIPTED = ["--pipeline", "replay_testkit:make_pipeline", "--block-size", "4", "--no-progress"]


@pytest.fixture
def inputs(tmp_path):
    folder = tmp_path / "inputs"
    folder.mkdir()
    return [make_input(folder / f"{name}.mcap", frames=9 + k) for k, name in enumerate(["a", "b", "c"])]


def sequential(paths, folder):
    folder.mkdir(exist_ok=True)
    out = {}
    for p in paths:
        out[p.stem] = folder / p.name
        assert main(["replay", str(p), "-o", str(out[p.stem]), *SCRIPTED]) == 0
    return out


def rows(outdir):
    return {r["name"]: r for r in json.loads((outdir / "summary.json").read_text())["inputs"]}


def test_corrupt_input_fails_alone(inputs, tmp_path, capsys):
    broken = inputs[0].with_name("broken.mcap")
    broken.write_bytes(inputs[0].read_bytes()[:3000])  # cut off: no footer
    out = tmp_path / "out"
    assert main(["batch", "replay", *map(str, inputs), str(broken), "-o", str(out), *SCRIPTED]) == 1
    printed = capsys.readouterr().out
    bad = rows(out)["broken"]
    assert bad["status"] == "failed" and "broken.mcap" in bad["error"] and "truncated" in bad["error"]
    assert "\n" not in bad["error"] and f"FAIL  broken: {bad['error']}" in printed
    assert not (out / "broken.mcap").exists()
    reference = sequential(inputs, tmp_path / "seq")
    for p in inputs:
        assert rows(out)[p.stem]["status"] == "ok"
        assert_same_replay(reference[p.stem], out / p.name)
    assert "4 inputs: 3 ok, 1 failed" in printed
    assert "[1/4] " in printed and "ETA" in printed and "[4/4] " in printed  # a line per finished input
    assert sorted(f.name for f in out.iterdir()) == sorted(  # nothing half-written left behind
        [*(f"{p.stem}.mcap" for p in inputs), *(f"{p.stem}.eval.json" for p in inputs), "summary.json"])


def test_killed_worker_is_retried_with_the_same_bytes(inputs, tmp_path, monkeypatch, capsys):
    marker = tmp_path / "died"
    monkeypatch.setenv(DIE_MARKER_ENV, str(marker))
    out = tmp_path / "out"
    assert main(["batch", "replay", str(inputs[0].parent), "-o", str(out), *SCRIPTED,
                 "--pipeline", "test_batch_support:die_once_pipeline"]) == 0
    assert marker.exists(), "a worker was killed"
    reference = sequential(inputs, tmp_path / "seq")
    for p in inputs:
        assert_same_replay(reference[p.stem], out / p.name)
    attempts = sorted(r["attempts"] for r in rows(out).values())
    assert attempts[0] == 1 and attempts[-1] == 2  # the killed task (and any it shared the pool with) re-ran once


def test_resume_skips_complete_outputs(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    args = ["batch", "replay", str(inputs[0].parent), "-o", str(out), *SCRIPTED]
    assert main(args) == 0
    stamps = {p.stem: (out / p.name).stat().st_mtime_ns for p in inputs}
    (out / "b.eval.json").unlink()  # interrupted after the replay, before its evaluation
    (out / "c.mcap").unlink()  # interrupted during the replay
    capsys.readouterr()
    assert main(args) == 1  # without --resume, existing outputs are not overwritten
    again = rows(out)
    assert "already exists" in again["a"]["error"] and "a.mcap" in again["a"]["error"]
    assert again["c"]["status"] == "ok"
    (out / "c.mcap").unlink()
    capsys.readouterr()
    assert main([*args, "--resume"]) == 0
    printed = capsys.readouterr().out
    assert "SKIP  a: complete output there (--resume)" in printed
    assert (out / "a.mcap").stat().st_mtime_ns == stamps["a"]
    assert (out / "b.mcap").stat().st_mtime_ns == stamps["b"] and (out / "b.eval.json").is_file()  # eval only
    assert (out / "c.mcap").exists()
    reference = sequential(inputs, tmp_path / "seq")
    for p in inputs:
        assert_same_replay(reference[p.stem], out / p.name)
    summary = rows(out)
    assert [summary[n]["status"] for n in "abc"] == ["skipped", "ok", "ok"]
    assert all(summary[n]["metrics"]["ate_rmse"] > 0 for n in "abc")  # skipped rows keep their metrics


def test_manifests_give_names_overrides_and_ground_truth(tmp_path, capsys):
    folder = tmp_path / "m"
    folder.mkdir()
    make_input(folder / "with_gt.mcap", frames=10)
    make_input(folder / "no_gt.mcap", frames=10, with_gt=False)
    (folder / "list.toml").write_text(
        '[defaults]\nset = ["seed=3"]\n'
        '[[input]]\npath = "with_gt.mcap"\nname = "first"\nset = ["geometry.block_size=5"]\n'
        '[[input]]\npath = "no_gt.mcap"\nname = "scored"\nground_truth = "with_gt.mcap"\n')
    (folder / "list.json").write_text(json.dumps({"input": [{"path": "no_gt.mcap", "name": "unscored"}]}))
    out = tmp_path / "out"
    assert main(["batch", "replay", str(folder / "list.toml"), str(folder / "list.json"), "-o", str(out),
                 "--align", "none", *SCRIPTED]) == 0  # (no-GT input: identity poses, nothing to align)
    from data_schemas import topics as T
    from data_schemas.reader import McapFile

    config = {n: json.loads(McapFile(out / f"{n}.mcap").metadata()[T.REPLAY_METADATA]["config"])
              for n in ("first", "scored", "unscored")}
    assert config["first"]["geometry"]["block_size"] == 5 and config["first"]["seed"] == 3
    assert config["scored"]["geometry"]["block_size"] == 4 and config["scored"]["seed"] == 3
    assert config["unscored"]["seed"] == 0  # the TOML manifest's defaults are its own
    assert (out / "first.eval.json").is_file() and (out / "scored.eval.json").is_file()
    assert not (out / "unscored.eval.json").exists()
    summary = rows(out)
    assert summary["scored"]["metrics"]["ate_rmse"] > 0 and summary["unscored"]["metrics"] == {}


@pytest.mark.parametrize("make_args,message", [
    (lambda d: [str(d / "missing.mcap")], "missing.mcap: no such file or folder"),
    (lambda d: [str(d / "x" / "a.mcap"), str(d / "y" / "a.mcap")], "two inputs would write the same output a.mcap"),
    (lambda d: [str(d / "bad.toml")], "unknown key(s) colour"),
    (lambda d: [str(d / "x" / "a.mcap"), "--engine", "local", "--address", "auto"], "--address is for --engine ray"),
    (lambda d: [str(d / "x" / "a.mcap"), "--set", "geometry.nope=1"], "nope"),
])
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, make_args, message):
    for sub in ("x", "y"):
        (tmp_path / sub).mkdir()
        make_input(tmp_path / sub / "a.mcap", frames=4)
    (tmp_path / "bad.toml").write_text('[[input]]\npath = "x/a.mcap"\ncolour = 1\n')
    assert main(["batch", "replay", *make_args(tmp_path), "-o", str(tmp_path / "out"), *SCRIPTED]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out" / "summary.json").exists()


def test_parallel_regress_updates_goldens_and_isolates_a_broken_entry(tmp_path, capsys):
    (tmp_path / "inputs").mkdir()
    make_input(tmp_path / "inputs" / "short.mcap", frames=9)
    entries = "".join(f'[[recording]]\nname = "{n}"\ninput = "inputs/{f}"\ngolden = "golden/{n}.mcap"\nevery = {e}\n'
                      for n, f, e in [("short", "short.mcap", 1), ("every2", "short.mcap", 2)])
    header = ('[defaults]\npipeline = "replay_testkit:make_pipeline"\nset = ["geometry.block_size=4", "threads=1"]\n')
    (tmp_path / "suite.toml").write_text(header + entries)
    assert main(["regress", str(tmp_path), "--engine", "local", "--update"]) == 0
    assert "NEW   short" in capsys.readouterr().out
    sequential = tmp_path / "seq"
    assert main(["regress", str(tmp_path), "--work", str(sequential)]) == 0  # goldens = sequential outputs
    assert_same_replay(tmp_path / "golden" / "every2.mcap", sequential / "every2.mcap")
    broken = '[[recording]]\nname = "gone"\ninput = "inputs/missing.mcap"\ngolden = "golden/gone.mcap"\n'
    (tmp_path / "suite.toml").write_text(header + entries + broken)
    capsys.readouterr()
    assert main(["regress", str(tmp_path), "--engine", "local"]) == 1
    out = capsys.readouterr().out
    assert "PASS  short:" in out and "PASS  every2:" in out and "FAIL  gone:" in out and "missing.mcap" in out
    table = out[out.index("entry "):]
    assert [line.split()[:2] for line in table.splitlines()[2:5]] == [["short", "pass"], ["every2", "pass"],
                                                                       ["gone", "error"]]
    assert "3 recordings: 2 passed, 1 regressed" in out


def test_ctrl_c_stops_every_worker_and_resume_finishes(inputs, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from terminal_signals import hear_ctrl_c
    from test_batch_support import worker_env

    out = tmp_path / "out"
    extra = make_input(inputs[0].parent / "d.mcap", frames=9)
    args = [sys.executable, "-m", "scenevggt", "batch", "replay", str(inputs[0].parent), "-o", str(out),
            "--block-size", "4", "--no-progress", "--pipeline", "test_batch_support:slow_pipeline"]
    env = dict(os.environ, **worker_env())
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=hear_ctrl_c)  # its own group, as a terminal's job
    deadline = time.monotonic() + 120
    while not list(out.glob(".*.incomplete.mcap.*")) and time.monotonic() < deadline:  # a replay is writing
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "rerun with --resume" in stderr
    def group_alive() -> bool:
        try:
            os.killpg(proc.pid, 0)
            return True
        except ProcessLookupError:
            return False

    deadline = time.monotonic() + 20  # exited workers may sit a moment as zombies until they are reaped
    while group_alive() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not group_alive(), "a worker process outlived the batch"
    summary = rows(out)
    assert len(summary) == 4 and any(r["status"] in ("interrupted", "not-run") for r in summary.values())
    assert not list(out.glob(".*.tmp"))  # the interrupted replays kept their work as NAME.incomplete.mcap
    done = [n for n, r in summary.items() if r["status"] == "ok"]
    assert main(["batch", "replay", str(inputs[0].parent), "-o", str(out), *SCRIPTED, "--resume"]) == 0
    reference = sequential([*inputs, extra], tmp_path / "seq")
    for name in summary:
        assert_same_replay(reference[name], out / f"{name}.mcap")
    assert all(rows(out)[n]["status"] == "skipped" for n in done)
    assert not list(out.glob("*incomplete*"))


def test_eta_comes_from_the_throughput_so_far(monkeypatch, capsys):
    from scenevggt.batch import progress as P

    clock = [100.0]
    monkeypatch.setattr(P.time, "monotonic", lambda: clock[0])
    bar = P.BatchProgress(10, bar=False)
    bar.finished("skipped one", counted=False)  # instant: says nothing about the rate
    assert bar.eta_s() is None
    clock[0] += 20.0
    bar.finished("a")
    bar.finished("b")  # 2 inputs in 20 s, 7 to go
    assert bar.eta_s() == pytest.approx(70.0)
    lines = capsys.readouterr().out.splitlines()
    assert lines == ["[1/10] skipped one", "[2/10] a  ETA 2m40s", "[3/10] b  ETA 1m10s"]
    assert P.format_duration(7300) == "2h01m"
