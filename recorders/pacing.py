"""Frame pacing against a clock of data time, without drift: one pacer for replay and for recorders.

Every frame is scheduled on an absolute deadline `start + (t - t0) / rate` of a monotonic clock, not by
cumulative sleeps, so lateness never accumulates over a long file: a late frame (slow pipeline) is
simply fed at once and the next deadline is unchanged. The last `spin_ns` before a deadline are
busy-waited because `time.sleep` alone overshoots by up to a scheduler tick under load.
"""

from __future__ import annotations

import time
from typing import Callable

DEFAULT_SPIN_NS = 1_000_000


class Pacer:
    """`wait(t_ns)` blocks until frame time `t_ns` is due; returns lateness (actual - scheduled) in ns."""

    def __init__(self, rate: float, *, clock: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep, spin_ns: int = DEFAULT_SPIN_NS) -> None:
        if rate < 0:
            raise ValueError(f"rate must be >= 0 (0 = as fast as possible), got {rate}")
        self.rate = float(rate)
        self._clock = clock
        self._sleep = sleep
        self._spin_ns = int(spin_ns)
        self._t0: int | None = None
        self._start: int | None = None

    @property
    def active(self) -> bool:
        return self.rate > 0

    def scheduled(self, t_ns: int) -> int:
        """The monotonic-clock deadline of data time `t_ns` (the first call fixes the origin)."""
        if self._t0 is None:
            self._t0 = int(t_ns)
            self._start = self._clock()
        return self._start + round((int(t_ns) - self._t0) / self.rate)

    def wait(self, t_ns: int) -> int:
        if not self.active:
            return 0
        deadline = self.scheduled(t_ns)
        while True:
            remaining = deadline - self._clock()
            if remaining <= 0:
                break
            if remaining > self._spin_ns:
                self._sleep((remaining - self._spin_ns) / 1e9)
        return self._clock() - deadline


class FixedRatePacer:
    """For sources with no clock of their own (a video file, a synthetic pattern): frame k is due at k / fps.

    The same deadline scheme as `Pacer` at rate 1; `fps=None` (or 0) never waits.
    """

    def __init__(self, fps: float | None, **clock_options) -> None:
        self.period_ns = int(round(1e9 / fps)) if fps else 0
        self._pacer = Pacer(1.0 if self.period_ns else 0.0, **clock_options)
        self._count = 0

    def wait(self) -> None:
        self._pacer.wait(self._count * self.period_ns)
        self._count += 1
