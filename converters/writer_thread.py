"""`McapWriter.write` calls moved onto one thread of their own, in the caller's order (so the same bytes).

The writer is the serial stage of a conversion: per RGB-D frame it copies ~2 MB into its chunk, LZ4-compresses
and CRCs it (~5 ms here). On the caller's thread that work alternated with handing out decode jobs and
building ground-truth messages; on its own thread it overlaps them, and LZ4/CRC release the GIL. A write that
fails on the thread surfaces on the caller's next `write` or at `close`, so the `McapWriter` context still
aborts and nothing appears at the target.
"""

from __future__ import annotations

import queue
import threading
from typing import Any

from data_schemas.writer import McapWriter

_STOP = object()


class WriterThread:
    """Use as a context manager inside `with McapWriter(...)`; leaving it waits for every queued write."""

    def __init__(self, writer: McapWriter, depth: int = 32) -> None:
        self._writer = writer
        self._queue: queue.Queue = queue.Queue(maxsize=depth)  # bounded: memory stays a few frames
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="mcap-writer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if self._error is None:  # after a failure, drain without writing
                try:
                    self._writer.write(*item)
                except BaseException as exc:  # noqa: BLE001 - re-raised on the caller's thread
                    self._error = exc

    def write(self, topic: str, message: Any, log_time_ns: int) -> None:
        if self._error is not None:
            self._raise()
        self._queue.put((topic, message, log_time_ns))

    def close(self) -> None:
        """Wait until every queued message is written; raise the first write error, if any."""
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join()
        if self._error is not None:
            self._raise()

    def _raise(self) -> None:
        raise self._error

    def __enter__(self) -> "WriterThread":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
            return
        self._error = self._error or exc  # stop writing; the McapWriter aborts
        self._queue.put(_STOP)
        self._thread.join()
