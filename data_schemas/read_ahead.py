"""An iterable run on a worker thread, a bounded number of items ahead of its consumer.

Replay reads frames this way and announces each to the pipeline as soon as it is read: the `rgbd` backend
starts tracking it then, so the next block is tracked while the pipeline maps and writes the last one. The
synthetic writer renders the next frames while it encodes this one. The consumer still gets every item, in
order; at most `ahead` items wait read but not consumed, so memory stays bounded. Errors reach the consumer.
"""

from __future__ import annotations

import queue
import threading
from typing import Callable, Generic, Iterable, Iterator, TypeVar

T = TypeVar("T")

_END = object()


class _Failed:
    def __init__(self, error: BaseException) -> None:
        self.error = error


class ReadAhead(Generic[T]):
    """Iterate `items` on a worker thread, calling `announce(item)` there before each is handed on."""

    def __init__(self, items: Iterable[T], ahead: int, announce: Callable[[T], None] | None = None,
                 name: str = "read-ahead") -> None:
        if ahead < 1:
            raise ValueError(f"ahead must be >= 1 (got {ahead})")
        self._items = items
        self._announce = announce
        self._queue: queue.Queue = queue.Queue(maxsize=ahead)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._started = False

    def _put(self, item: object) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _run(self) -> None:
        iterator = iter(self._items)
        try:
            for item in iterator:
                if self._stop.is_set():
                    break
                if self._announce is not None:
                    self._announce(item)
                if not self._put(item):
                    break
            else:
                self._put(_END)
        except BaseException as error:  # handed to the consumer, raised there
            self._put(_Failed(error))
        finally:
            close = getattr(iterator, "close", None)
            if close is not None:
                close()

    def __iter__(self) -> Iterator[T]:
        if self._started:
            raise RuntimeError("a ReadAhead is iterated once")
        self._started = True
        self._thread.start()
        try:
            while True:
                item = self._queue.get()
                if item is _END:
                    return
                if isinstance(item, _Failed):
                    raise item.error
                yield item
        finally:
            self.close()

    def close(self) -> None:
        """Stop reading (the consumer stopped early or finished) and wait for the thread."""
        self._stop.set()
        while self._thread.is_alive():
            try:  # unblock a producer waiting on a full queue
                self._queue.get_nowait()
            except queue.Empty:
                pass
            self._thread.join(timeout=0.05)
