"""Real-time pacing for sources that are not real time themselves (a video file, a synthetic pattern)."""

from __future__ import annotations

import time


class Pacer:
    """Releases frame k at start + k / fps (monotonic clock); never sleeps when fps is None."""

    def __init__(self, fps: float | None) -> None:
        self.period_ns = int(round(1e9 / fps)) if fps else 0
        self._start: int | None = None
        self._count = 0

    def wait(self) -> None:
        if not self.period_ns:
            return
        now = time.monotonic_ns()
        if self._start is None:
            self._start = now
        due = self._start + self._count * self.period_ns
        self._count += 1
        if due > now:
            time.sleep((due - now) / 1e9)
