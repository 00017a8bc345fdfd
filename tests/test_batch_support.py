"""Helpers shared by the batch tests (no tests here): byte comparison of replays, a worker that dies once,
tiny synthetic inputs, and a local Ray instance the way CI starts one (2 CPUs)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from data_schemas import topics as T
from data_schemas.reader import McapFile
from scenevggt.diff import diff_files

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
DIE_MARKER_ENV = "SCENEVGGT_TEST_DIE_MARKER"


def deterministic_content(path: Path):
    """Everything a replay promises to reproduce: the non-diagnostics messages byte for byte, the channels
    (with their metadata and counts) and the file metadata (config, digests, options)."""
    f = McapFile(path)
    messages = [(m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.schema_name, m.raw)
                for m in f.messages() if T.TOPICS[m.topic].deterministic]
    channels = [(c.topic, c.schema_name, c.schema_encoding, c.message_encoding, c.metadata, c.message_count)
                for c in f.channels()]
    return messages, channels, f.metadata()


def assert_same_replay(expected: Path, actual: Path) -> None:
    a, b = deterministic_content(expected), deterministic_content(actual)
    assert len(a[0]) > 20, f"{expected}: too few messages to compare"
    assert a[0] == b[0], f"{actual}: messages differ from {expected}"
    assert a[1] == b[1], f"{actual}: channels differ from {expected}"
    assert a[2] == b[2], f"{actual}: metadata differs from {expected}"
    assert diff_files(expected, actual).ok


def die_once_pipeline(config):
    """Pipeline factory: the first task anywhere to call it SIGKILLs its own worker (as the OOM killer
    would); every later call builds the scripted test pipeline."""
    from replay_testkit import make_pipeline

    marker = Path(os.environ[DIE_MARKER_ENV])
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return make_pipeline(config)
    os.kill(os.getpid(), signal.SIGKILL)
    raise AssertionError("unreachable")


def make_synth_inputs(folder: Path, count: int = 4, frames: int = 20) -> list[Path]:
    from converters.synthetic import SynthConfig, generate_synthetic_mcap

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed in range(count):
        path = folder / f"session{seed}.mcap"
        generate_synthetic_mcap(path, SynthConfig(seed=seed, frames=frames, width=128, height=96))
        paths.append(path)
    return paths


def tiny_suite(folder: Path) -> Path:
    """A regression suite like the project's (real pipeline, realistic synthetic scene) but 20 frames at 128x96,
    its golden written by a sequential `regress --update`: what an engine's run must then pass."""
    from scenevggt.cli import main

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "suite.toml").write_text(
        '[defaults]\nset = ["threads=1", "semantics.segmenter=recorded"]\n'
        '[[recording]]\nname = "tiny"\ngolden = "golden/tiny.mcap"\n'
        'synth = { seed = 1, frames = 20, width = 128, height = 96, sensor = "kinect", masks = "noisy" }\n')
    assert main(["regress", str(folder), "--update", "--work", str(folder / "update")]) == 0
    return folder


def worker_env() -> dict[str, str]:
    """What a worker process needs to import this tree and the test kits (Ray workers do not get our sys.path)."""
    parts = [str(REPO), str(TESTS)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return {"PYTHONPATH": os.pathsep.join(parts)}


def slow_pipeline(config):
    """The scripted pipeline at 0.25 s a frame: a batch that is still running when the test presses Ctrl-C."""
    import time

    from replay_testkit import make_pipeline

    pipeline = make_pipeline(config)
    push = pipeline.push

    def slow_push(frame):
        time.sleep(0.25)
        return push(frame)

    pipeline.push = slow_push
    return pipeline
