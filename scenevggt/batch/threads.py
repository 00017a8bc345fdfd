"""Pin a task's threads so that parallel tasks do not fight over the same cores.

Environment variables reach thread pools started later (OpenMP in Open3D / torch, BLAS); torch and OpenCV
are also told directly when they are loaded already (importing torch just to tell it would cost a CPU worker
seconds of start-up, and its determinism step more: see `replay.determinism`). Outputs do not depend on the
thread count (the batch tests compare against plain replays run with the default count).
"""

from __future__ import annotations

import os
import sys

THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def threads_per_task(cpus: int, parallel: int) -> int:
    """Each task's share of the cores (at least one)."""
    return max(1, cpus // max(1, parallel))


def pin_env(threads: int) -> None:
    """Before heavy imports (process-pool initializer): thread pools read these when they start."""
    for name in THREAD_ENV:
        os.environ[name] = str(threads)


def pin_threads(threads: int) -> None:
    """Now, in this process: environment plus torch / OpenCV thread counts."""
    pin_env(threads)
    try:
        import cv2

        cv2.setNumThreads(threads)
    except ImportError:  # pragma: no cover - opencv is a core dependency
        pass
    torch = sys.modules.get("torch")
    if torch is not None:  # not loaded yet: it reads OMP_NUM_THREADS when it is
        torch.set_num_threads(threads)


_pinned: int | None = None


def pin_task_threads(threads: int) -> None:
    """Pin, and remember the count so that `repin()` can restore it after code that resets it."""
    global _pinned
    _pinned = threads
    pin_threads(threads)


def repin() -> None:
    """Restore this worker's pinned count (replay's determinism step sets torch / OpenCV to config.threads)."""
    if _pinned is not None:
        pin_threads(_pinned)


def pinned(factory):
    """A pipeline factory that re-pins this worker's threads first (replay calls it after its determinism step)."""
    def build(config):
        repin()
        return factory(config)

    return build
