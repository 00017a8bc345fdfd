"""What every converter shares: the progress bar and the final report."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, TypeVar

from tqdm import tqdm

from data_schemas import CONTRACT_VERSION

T = TypeVar("T")

CONVERTER_VERSION = f"0.1.0+contract{CONTRACT_VERSION}"


def progress(items: Iterable[T], total: int | None, desc: str) -> Iterator[T]:
    """A progress bar on stderr (quiet when stderr is not a terminal and the job is short)."""
    disable = not sys.stderr.isatty() and (total or 0) < 200
    return iter(tqdm(items, total=total, desc=desc, unit="frame", disable=disable, file=sys.stderr,
                     dynamic_ncols=True, leave=False))


@dataclass
class ConversionReport:
    output: Path
    frames: int = 0
    pairs: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    duration_s: float = 0.0  # data time span
    notes: list[str] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)
    elapsed_s: float = 0.0

    def finish(self) -> "ConversionReport":
        self.elapsed_s = time.perf_counter() - self.started
        return self

    def text(self) -> str:
        size = self.output.stat().st_size if self.output.exists() else 0
        speed = self.frames / self.elapsed_s if self.elapsed_s > 0 else float("inf")
        dropped = ", ".join(f"{k}: {v}" for k, v in sorted(self.dropped.items())) or "none"
        lines = [f"wrote {self.output}",
                 f"  frames {self.frames}, colour-depth pairs {self.pairs}, dropped {dropped}",
                 f"  duration {self.duration_s:.3f} s of data, output {size / 1e6:.1f} MB, "
                 f"{self.elapsed_s:.2f} s ({speed:.1f} frames/s)"]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)
