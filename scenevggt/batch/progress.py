"""Batch progress: one line per finished input (with the ETA), plus an overall bar when stderr is a TTY."""

from __future__ import annotations

import sys
import time
from typing import IO


def format_duration(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    if seconds < 60:
        return f"{seconds}s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes}m{seconds:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"


class BatchProgress:
    """ETA from the throughput so far (finished inputs per second of wall time), so parallelism counts."""

    def __init__(self, total: int, *, desc: str = "batch", out: IO[str] | None = None,
                 bar: bool | None = None) -> None:
        """`bar`: None shows it when stderr is a terminal."""
        from tqdm import tqdm

        self.total = total
        self.done = 0
        self._fresh = 0  # finished in this run (the ETA's sample)
        self.out = out or sys.stdout
        self.started = time.monotonic()
        show_bar = sys.stderr.isatty() if bar is None else bar
        self.bar = tqdm(total=total, desc=desc, unit="input", file=sys.stderr,
                        disable=not show_bar, dynamic_ncols=True)

    def eta_s(self) -> float | None:
        if not self._fresh:
            return None
        rate = self._fresh / max(time.monotonic() - self.started, 1e-9)
        return (self.total - self.done) / rate

    def finished(self, text: str, *, counted: bool = True) -> None:
        """`counted=False`: a skipped input (it took no time, so it says nothing about the ETA)."""
        self.done += 1
        self._fresh += counted
        eta = self.eta_s()
        tail = "" if self.done >= self.total else f"  ETA {format_duration(eta)}" if eta is not None else ""
        line = f"[{self.done}/{self.total}] {text}{tail}"
        if self.bar.disable:
            print(line, file=self.out, flush=True)
        else:
            self.bar.write(line, file=self.out)
            self.bar.update(1)

    def close(self) -> None:
        self.bar.close()
