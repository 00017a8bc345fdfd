"""The live status line on stderr: frames, fps, drops, file size (carriage-return updates on a terminal,
one line per update otherwise, so logs and tests can read it)."""

from __future__ import annotations

import sys
import time
from collections import deque


def human_bytes(n: int) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} GB"


class StatusLine:
    def __init__(self, stream=None, interval_s: float = 0.5, enabled: bool = True) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.interval_s = interval_s
        self.enabled = enabled
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0
        self._times: deque[tuple[float, int]] = deque(maxlen=32)
        self._shown = False
        self._started = time.monotonic()

    def update(self, *, frames: int, dropped: int, flushed: int, size_bytes: int, skipped: int | None = None,
               force: bool = False) -> None:
        now = time.monotonic()
        self._times.append((now, frames))
        if not self.enabled or (not force and now - self._last < self.interval_s):
            return
        self._last = now
        text = (f"recording: {frames} frames  {self._rate_text()}  dropped={dropped}  flushed={flushed}  "
                f"{human_bytes(size_bytes)}")
        if skipped is not None:
            text += f"  pipeline skipped={skipped}"
        if self._tty:
            self.stream.write("\r" + text + "\033[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._shown = True

    def _rate_text(self) -> str:
        """The recent frame rate; while no new frames come in (e.g. the writer draining after a fast synthetic
        source), the average since the start, so the line agrees with the final report instead of saying 0."""
        t0, f0 = self._times[0]
        t1, f1 = self._times[-1]
        if t1 > t0 and f1 > f0:
            return f"{(f1 - f0) / (t1 - t0):5.1f} fps"
        if t1 > self._started:
            return f"{f1 / (t1 - self._started):5.1f} fps"
        return "  --- fps"

    def end(self) -> None:
        if self.enabled and self._tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()
