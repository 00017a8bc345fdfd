"""Read and decode the next frames on a second thread while the pipeline works on the current one.

Decompressing chunks and decoding PNGs is a tenth of a replay's time on a real RGB-D recording, and the
pipeline is single-threaded by design (deterministic odometry), so the decoding fits on a core that would
otherwise idle; OpenCV's and the decompressors' C code releases the GIL. Only the order of work changes,
never its result: the frames come out exactly as the source yields them. At most `depth` decoded frames
wait at any time, so host memory stays bounded.
"""

from __future__ import annotations

import queue
import threading
from typing import Iterable, Iterator, TypeVar

Item = TypeVar("Item")

_END = object()


def prefetched(items: Iterable[Item], depth: int = 4) -> Iterator[Item]:
    """`items`, produced up to `depth` ahead on a daemon thread; the producer's exception is raised here, at
    the point its item would have come. Closing the iterator early stops the producer."""
    if depth < 1:
        yield from items
        return
    ready: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(entry: object) -> bool:
        while not stop.is_set():
            try:
                ready.put(entry, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for item in items:
                if not put((item, None)):
                    return
            put((_END, None))
        except BaseException as exc:  # handed to the consumer, raised there
            put((_END, exc))

    worker = threading.Thread(target=produce, name="frame-prefetch", daemon=True)
    worker.start()
    try:
        while True:
            item, error = ready.get()
            if item is _END:
                if error is not None:
                    raise error
                return
            yield item
    finally:
        stop.set()
        worker.join(timeout=5.0)
