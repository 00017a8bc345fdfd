"""Emit a bag's messages in header-stamp order, so the MCAP's log times run forward.

A bag is sorted by record time; header stamps lag it by different amounts per topic (capture, driver,
network), so across topics they interleave out of order. A heap holding a bounded window of bag time
puts them back in order; a message whose stamp lags by more than the window is written late (counted).
"""

from __future__ import annotations

import heapq
from typing import Any, Callable

DEFAULT_WINDOW_NS = 1_000_000_000


class StampOrder:
    def __init__(self, emit: Callable[[str, Any, int], None], window_ns: int = DEFAULT_WINDOW_NS) -> None:
        self._emit = emit
        self._window = int(window_ns)
        self._heap: list[tuple[int, int, str, Any]] = []
        self._seq = 0  # keeps push order among equal stamps (calibration before its image)
        self._last = -1
        self.late = 0  # messages that could not be put in order

    def push(self, topic: str, message: Any, stamp_ns: int, bag_time_ns: int) -> None:
        heapq.heappush(self._heap, (int(stamp_ns), self._seq, topic, message))
        self._seq += 1
        while self._heap and self._heap[0][0] < bag_time_ns - self._window:
            self._pop()

    def _pop(self) -> None:
        stamp, _, topic, message = heapq.heappop(self._heap)
        if stamp < self._last:
            self.late += 1
        self._last = max(self._last, stamp)
        self._emit(topic, message, stamp)

    def flush(self) -> None:
        while self._heap:
            self._pop()
