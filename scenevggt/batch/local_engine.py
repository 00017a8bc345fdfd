"""The `local` engine: a pool of worker processes on this machine, one task per core, threads pinned.

Workers are spawned (not forked: torch and OpenMP do not survive a fork with threads running) and reused
across tasks, so each pays the heavy imports once. A worker that dies takes the pool with it; the finished
tasks are kept, the ones that were running are re-run (see `run_local`), the rest go on in a fresh pool.
Workers ignore SIGINT outside a replay: Ctrl-C lets the running replays stop cleanly (theirs is the
replay's own handler), queued tasks are cancelled, and the KeyboardInterrupt reaches the caller.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable

from .engine import EngineSpec, Outcome, one_line
from .threads import pin_env, pin_task_threads, threads_per_task


def _init_worker(threads: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    pin_env(threads)


def _call(fn: Callable[[Any], Any], payload: Any, threads: int) -> Any:
    pin_task_threads(threads)
    return fn(payload)


def cpu_count() -> int:
    """Cores this process may use (the affinity mask, not the machine's total)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _pool_pass(fn: Callable[[Any], Any], payloads: list[Any], order: list[int], parallel: int, threads: int,
               attempts: list[int], finish: Callable[[Outcome], None]) -> tuple[list[int], list[int]]:
    """Run `order` in one pool until done or a worker dies; returns (running at the death, not started)."""
    pool = ProcessPoolExecutor(parallel, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker,
                               initargs=(threads,))
    todo, running, broken = list(order), {}, []
    try:
        while todo or running:
            while todo and len(running) < parallel and not broken:  # after a death, start nothing new
                i = todo.pop(0)
                attempts[i] += 1
                running[pool.submit(_call, fn, payloads[i], threads)] = i
            if not running:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                i = running.pop(future)
                try:
                    finish(Outcome(i, value=future.result(), attempts=attempts[i]))
                except BrokenProcessPool:
                    broken.append(i)
                except Exception as exc:  # escaped the task function, or could not be pickled
                    finish(Outcome(i, error=one_line(exc), attempts=attempts[i]))
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return sorted(broken), todo


def run_local(fn: Callable[[Any], Any], payloads: list[Any], spec: EngineSpec,
              on_done: Callable[[Outcome], None] | None) -> list[Outcome]:
    """A death in a shared pool cannot be pinned on one task: the tasks that were running are re-run one at a
    time, each alone in a pool, where a death is its own (`retries` such re-runs at most, then it fails)."""
    cores = cpu_count()
    parallel = min(spec.max_parallel or cores, len(payloads))
    threads = threads_per_task(cores, parallel)
    attempts = [0] * len(payloads)
    outcomes: list[Outcome] = []

    def finish(outcome: Outcome) -> None:
        outcomes.append(outcome)
        if on_done:
            on_done(outcome)

    todo = list(range(len(payloads)))
    while todo:
        suspects, todo = _pool_pass(fn, payloads, todo, parallel, threads, attempts, finish)
        for i in suspects:
            while True:
                if attempts[i] > spec.retries:
                    finish(Outcome(i, error=f"its worker process died ({attempts[i]} runs; killed, or out of "
                                            f"memory?)", attempts=attempts[i]))
                    break
                if not _pool_pass(fn, payloads, [i], 1, threads, attempts, finish)[0]:
                    break
    return outcomes
