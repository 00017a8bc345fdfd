"""The one loop that drives a pipeline: push every frame, finish, hand each block result on.

Replay (`scenevggt.replay.runner`), live mode and the replay of a live session (`live.py`) and the
semantic scoring (`scenevggt.eval.semantic_scoring`) all run it, so a pipeline sees the same calls in the
same order whoever drives it. It needs only `push(frame)` / `finish()` (the Pipeline protocol), so it
does not depend on the pipeline package. What a driver does before each push (pacing, a stop request,
copying the input, keeping ground truth for scoring) happens in the `frames` iterator it passes in.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Callable, Iterable, Iterator, Protocol

from data_schemas.read_ahead import ReadAhead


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


#: Frames read ahead when the pipeline does not say its block size: one default block.
DEFAULT_READ_AHEAD = 10


@contextmanager
def announced(pipeline: Any, frames: Iterable[Any], ahead: int | None = None) -> Iterator[Iterable[Any]]:
    """`frames` read on a thread `ahead` frames in front (default: the pipeline's block; 0: not read ahead), each
    announced to the pipeline (`prefetch`) before it is pushed, so its backend can start on it; the frames
    themselves when the pipeline takes no announcements. On exit, however the run ends, the reader stops and the
    pipeline's worker threads are closed (`close`; both methods are optional in the protocol)."""
    announce = getattr(pipeline, "prefetch", None)
    if ahead is None:
        geometry = getattr(getattr(pipeline, "config", None), "geometry", None)
        ahead = int(getattr(geometry, "block_size", DEFAULT_READ_AHEAD))
    reader = ReadAhead(frames, ahead, announce) if announce is not None and ahead > 0 else None
    try:
        yield reader if reader is not None else frames
    finally:
        if reader is not None:
            reader.close()
        close = getattr(pipeline, "close", None)
        if close is not None:
            close()
