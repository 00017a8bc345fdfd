"""A whole batch: plan the tasks (with `--resume`, skip complete outputs), run them on an engine, summarise."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Callable

from scenevggt.config import PipelineConfig
from scenevggt.eval.evaluate import EvalOptions
from scenevggt.replay.options import ReplayOptions

from .engine import EngineSpec, Outcome, run_tasks
from .inputs import BatchInput
from .progress import BatchProgress
from .summary import format_table, summarize, write_summary
from .task import ReplayTask, TaskResult, flatten_metrics, ground_truth_for, run_replay_task

SUMMARY_NAME = "summary.json"


def _complete_output(path: Path) -> bool:
    """A replay output whose metadata says complete (replay renames only complete runs into place)."""
    from data_schemas import topics as T
    from data_schemas.reader import McapFile

    if not path.is_file():
        return False
    try:
        return McapFile(path).metadata().get(T.REPLAY_METADATA, {}).get("complete") == "true"
    except Exception:  # unreadable: not complete, replay it again
        return False


def _resumed(task: ReplayTask) -> TaskResult | ReplayTask:
    """A skipped row when output (and evaluation, if any) are there; else the task, maybe evaluation only."""
    if not _complete_output(task.output):
        return task
    try:
        gt = ground_truth_for(task) if task.evaluate else None
    except Exception:  # the task will say what is wrong with the input
        return task
    if gt is not None and not task.eval_output.is_file():
        return replace(task, replay_done=True)
    result = TaskResult(task.name, str(task.input), "skipped", output=str(task.output))
    if gt is not None:
        try:
            result.metrics = flatten_metrics(json.loads(task.eval_output.read_text()))
            result.eval_output = str(task.eval_output)
        except (OSError, ValueError):  # a broken eval file: evaluate again
            return replace(task, replay_done=True)
    return result


def plan_tasks(items: list[BatchInput], outdir: Path, make_config: Callable[[tuple[str, ...]], PipelineConfig],
               options: ReplayOptions, *, pipeline: str | None = None, evaluate: bool = True,
               eval_options: EvalOptions | None = None, resume: bool = False) -> list[ReplayTask | TaskResult]:
    """One entry per input, in order: a task to run, or the row of one not to run (already complete, with
    `resume`; an existing output, without `resume` or `force`).

    Whether an output may be overwritten is decided here, once: the tasks then run with `force`, so that a
    task re-run after its worker died replaces what its own first run left. Paths are absolute, so that a
    worker on another node (same shared file system) finds them."""
    outdir = outdir.resolve()
    forced = replace(options, force=True)
    plan: list[ReplayTask | TaskResult] = []
    for item in items:
        task = ReplayTask(item.name, item.path.resolve(), outdir / f"{item.name}.mcap",
                          outdir / f"{item.name}.eval.json", make_config(item.sets), forced, pipeline,
                          item.ground_truth.resolve() if item.ground_truth else None, evaluate,
                          eval_options or EvalOptions())
        if resume:
            plan.append(_resumed(task))
        elif task.output.exists() and not options.force:
            plan.append(TaskResult(task.name, str(task.input), "failed", error=f"{task.output}: output already "
                                   f"exists (use --force to overwrite, or --resume to skip it)"))
        else:
            plan.append(task)
    return plan


def _line(r: TaskResult) -> str:
    if r.status == "skipped":
        return f"SKIP  {r.name}: complete output there (--resume)"
    if not r.ok:
        return f"FAIL  {r.name}: {r.error}"
    brief = f", ATE {r.metrics['ate_rmse']:.4f} m" if r.metrics.get("ate_rmse") is not None else ""
    return f"OK    {r.name}: {r.frames} frames in {r.wall_s:.1f} s{brief}"


def run_batch(plan: list[ReplayTask | TaskResult], outdir: Path, spec: EngineSpec, *, vggt_gpus: float = 1.0,
              progress_bar: bool | None = None) -> list[TaskResult]:
    """Runs the tasks, prints a line per finished input, writes OUTDIR/summary.json; rows in input order.

    On Ctrl-C the summary is still written (rows not run say `not-run`), then KeyboardInterrupt goes on."""
    tasks = [p for p in plan if isinstance(p, ReplayTask)]
    rows: dict[str, TaskResult] = {p.name: p for p in plan if isinstance(p, TaskResult)}
    progress = BatchProgress(len(plan), bar=progress_bar)
    for r in rows.values():
        progress.finished(_line(r), counted=False)

    def done(outcome: Outcome) -> None:
        task = tasks[outcome.index]
        r = outcome.value if outcome.value is not None else TaskResult(task.name, str(task.input), "failed",
                                                                          error=outcome.error)
        r.attempts = outcome.attempts
        rows[task.name] = r
        progress.finished(_line(r))

    def gpus(task: ReplayTask) -> float:
        return vggt_gpus if task.config.geometry.backend == "vggt" else 0.0

    try:
        run_tasks(run_replay_task, tasks, spec, done, gpus=gpus)
    finally:
        progress.close()
        results = [rows.get(p.name) or TaskResult(p.name, str(p.input), "not-run",
                                                 error="Ctrl-C before it finished")
                   for p in plan]
        write_summary(outdir / SUMMARY_NAME, summarize(results))
    return results


def print_summary(results: list[TaskResult]) -> str:
    return format_table(summarize(results))
