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

    def update(self, *, frames: int, dropped: int, flushed: int, size_bytes: int, skipped: int | None = None,
               force: bool = False) -> None:
        now = time.monotonic()
        self._times.append((now, frames))
        if not self.enabled or (not force and now - self._last < self.interval_s):
            return
        self._last = now
        t0, f0 = self._times[0]
        fps = (frames - f0) / (now - t0) if now > t0 else 0.0
        text = (f"recording: {frames} frames  {fps:5.1f} fps  dropped={dropped}  flushed={flushed}  "
                f"{human_bytes(size_bytes)}")
        if skipped is not None:
            text += f"  pipeline skipped={skipped}"
        if self._tty:
            self.stream.write("\r" + text + "\033[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._shown = True

    def end(self) -> None:
        if self.enabled and self._tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()
