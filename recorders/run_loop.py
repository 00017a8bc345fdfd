"""The one loop that drives a pipeline: push every frame, finish, hand each block result on.

Replay (`scenevggt.replay.runner`), live mode and the replay of a live session (`live.py`) and the
semantic scoring (`scenevggt.eval.semantic_scoring`) all run it, so a pipeline sees the same calls in the
same order whoever drives it. It needs only `push(frame)` / `finish()` (the Pipeline protocol), so it
does not depend on the pipeline package. What a driver does before each push (pacing, a stop request,
copying the input, keeping ground truth for scoring) happens in the `frames` iterator it passes in.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Protocol


class Drivable(Protocol):
    def push(self, frame: Any) -> Any: ...

    def finish(self) -> Any: ...


def drive(pipeline: Drivable, frames: Iterable[Any], emit: Callable[[Any], None], *,
          pushed: Callable[[Any], None] | None = None) -> int:
    """Push each frame, then finish; every block result (None is no result) goes to `emit` at once.

    `pushed(frame)` runs after each push, before that push's result is emitted (counters, progress).
    Returns the number of frames pushed. An exception from `frames` (e.g. a stop request) ends the run
    before `finish`."""
    count = 0
    for frame in frames:
        result = pipeline.push(frame)
        count += 1
        if pushed is not None:
            pushed(frame)
        if result is not None:
            emit(result)
    result = pipeline.finish()
    if result is not None:
        emit(result)
    return count
