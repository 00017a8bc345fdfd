"""One batch task: replay one input with the ordinary replay code, then score it against ground truth.

Runs inside a worker (a pool process or a Ray worker) and never raises: a bad input, a pipeline crash or an
evaluation error becomes a failed `TaskResult` with one line naming the file and the problem.
"""

from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenevggt.config import PipelineConfig
from scenevggt.errors import ScenevggtError
from scenevggt.eval.evaluate import EvalOptions
from scenevggt.replay.options import ReplayOptions

from .engine import one_line

SETTING_KEYS = {"max_diff_s", "rpe_delta_frames", "match_radius_m", "event_window_s"}  # numbers in an eval report that are settings, not metrics


@dataclass(frozen=True)
class ReplayTask:
    name: str
    input: Path
    output: Path  # OUTDIR/<name>.mcap
    eval_output: Path  # OUTDIR/<name>.eval.json (written only when there is ground truth)
    config: PipelineConfig
    options: ReplayOptions
    pipeline: str | None = None  # module:function factory; None: the built-in pipeline
    ground_truth: Path | None = None  # None: the input itself, when it has ground-truth poses
    evaluate: bool = True
    eval_options: EvalOptions = field(default_factory=EvalOptions)
    replay_done: bool = False  # resume: the output is complete, only the evaluation is missing


@dataclass
class TaskResult:
    name: str
    input: str
    status: str  # ok | failed | interrupted | skipped (already complete, --resume)
    error: str | None = None
    output: str | None = None
    eval_output: str | None = None
    frames: int = 0
    wall_s: float = 0.0
    metrics: dict[str, float | None] = field(default_factory=dict)
    worker: str = ""  # host:pid that ran it
    attempts: int | None = None  # runs it took (local engine; Ray re-runs a task without telling)

    @property
    def ok(self) -> bool:
        return self.status in ("ok", "skipped")


def flatten_metrics(report: dict[str, Any], prefix: str = "") -> dict[str, float | None]:
    """Numbers of an eval report as `key` / `objects.key` (None kept: e.g. no seat answers to score)."""
    out: dict[str, float | None] = {}
    for key, value in report.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten_metrics(value, f"{name}."))
        elif key in SETTING_KEYS or isinstance(value, (str, list)):
            continue
        elif value is None or isinstance(value, (int, float)):
            out[name] = None if value is None else float(value)
    return out


def has_ground_truth(path: Path) -> bool:
    from data_schemas import topics as T
    from data_schemas.reader import McapFile

    return T.GT_POSE in McapFile(path).topics()


def ground_truth_for(task: ReplayTask) -> Path | None:
    if task.ground_truth is not None:
        return task.ground_truth
    return task.input if has_ground_truth(task.input) else None


def _evaluate(task: ReplayTask, gt: Path) -> dict[str, float | None]:
    from data_schemas.atomic import AtomicOutput
    from scenevggt.eval.evaluate import evaluate

    report, _, _ = evaluate(task.output, gt, task.eval_options)
    out = AtomicOutput(task.eval_output, force=True)  # derived from the output just written
    try:
        with open(out.tmp_path, "w") as f:
            json.dump(report, f, indent=1, sort_keys=True)
        out.commit()
    finally:
        out.discard()
    return flatten_metrics(report)


def run_replay_task(task: ReplayTask) -> TaskResult:
    from scenevggt.replay.config_args import built_in_factory, load_factory
    from scenevggt.replay.runner import replay

    from .threads import pinned

    result = TaskResult(task.name, str(task.input), "failed", worker=f"{socket.gethostname()}:{os.getpid()}")
    started = time.perf_counter()
    try:
        if not task.replay_done:
            factory = pinned(load_factory(task.pipeline) or built_in_factory())
            summary = replay(task.input, task.output, task.config, task.options, pipeline_factory=factory)
            result.frames = summary.frames_processed
            if not summary.complete:
                result.status = "interrupted"
                result.error = f"interrupted after {summary.frames_processed}/{summary.frames_total} frames"
                return result
        result.output = str(task.output)
        gt = ground_truth_for(task) if task.evaluate else None
        if gt is not None:
            try:
                result.metrics = _evaluate(task, gt)
            except ScenevggtError as exc:
                raise type(exc)(f"evaluating {task.output.name} against {gt}: {one_line(exc)}") from None
            result.eval_output = str(task.eval_output)
        result.status = "ok"
    except ScenevggtError as exc:
        result.error = one_line(exc)
    except Exception as exc:  # a pipeline bug on this input: report it, keep the batch going
        result.error = f"{task.input}: {type(exc).__name__}: {one_line(exc)}"
    finally:
        result.wall_s = time.perf_counter() - started
    return result
