"""An ordered thread-pool map: work on every core, results in input order, bounded memory.

Image decoding (OpenCV, zlib) releases the GIL, so threads scale; yielding strictly in input order keeps
the output file identical whatever the number of workers. At most `window` items are in flight.
"""

from __future__ import annotations

import os
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable, Iterable, Iterator, TypeVar

A = TypeVar("A")
R = TypeVar("R")


def default_workers() -> int:
    """Every core the process may use (2 on the CI machine), at most 8."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, min(8, n))


def ordered_map(fn: Callable[[A], R], items: Iterable[A], *, workers: int | None = None,
                window: int | None = None) -> Iterator[R]:
    """`map(fn, items)` computed by `workers` threads; an exception surfaces at its item's position."""
    workers = workers or default_workers()
    if workers <= 1:
        for item in items:
            yield fn(item)
        return
    window = window or 4 * workers
    pending: deque[Future] = deque()
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="convert")
    try:
        source = iter(items)
        exhausted = False
        while True:
            while not exhausted and len(pending) < window:
                try:
                    item = next(source)
                except StopIteration:
                    exhausted = True
                    break
                pending.append(pool.submit(fn, item))
            if not pending:
                return
            yield pending.popleft().result()
    finally:
        for future in pending:
            future.cancel()
        pool.shutdown(wait=True, cancel_futures=True)
