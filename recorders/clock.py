"""Capture-time stamps: a monotonic clock mapped once to Unix time, or a device clock mapped once.

Mapping once (not reading the wall clock per frame) keeps stamps strictly increasing even if NTP steps
the system clock during a recording.
"""

from __future__ import annotations

import time


class MonotonicClock:
    """Unix-epoch nanoseconds derived from `time.monotonic_ns()`, anchored when the clock is made."""

    def __init__(self) -> None:
        self._unix0 = time.time_ns()
        self._mono0 = time.monotonic_ns()
        self._last = 0

    def now_ns(self) -> int:
        t = self._unix0 + (time.monotonic_ns() - self._mono0)
        self._last = max(t, self._last + 1)  # strictly increasing even for two reads in the same tick
        return self._last


class DeviceClock:
    """Maps a device's own timestamps (any epoch) to Unix time with one offset taken at the first frame.

    `system_epoch=True` means the device already stamps in Unix time (e.g. RealSense global/system time).
    """

    def __init__(self, system_epoch: bool = False) -> None:
        self._system_epoch = system_epoch
        self._offset: int | None = None
        self._last = 0

    def to_unix_ns(self, device_ns: int) -> int:
        if self._offset is None:
            self._offset = 0 if self._system_epoch else time.time_ns() - int(device_ns)
        t = int(device_ns) + self._offset
        self._last = max(t, self._last + 1)
        return self._last
