"""What every converter shares: the progress bar and the final report."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, TypeVar

from tqdm import tqdm

from data_schemas import CONTRACT_VERSION
from .progress import progress_bar as _progress_bar
from .progress import progress_iter

T = TypeVar("T")

CONVERTER_VERSION = f"0.1.0+contract{CONTRACT_VERSION}"


def progress(items: Iterable[T], total: int | None, desc: str) -> Iterator[T]:
    """A progress bar on stderr when it is a terminal (`converters.progress`); the report is the summary."""
    return iter(progress_iter(items, total, desc))


def progress_bar(total: int | None, desc: str, unit: str = "frame") -> tqdm:
    """A manually updated bar (`.update(n)`, `.close()`), same terminal-only rule as `progress`."""
    return _progress_bar(total, desc, unit)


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

    @property
    def output_bytes(self) -> int:
        return self.output.stat().st_size if self.output.exists() else 0

    @property
    def frames_per_s(self) -> float:
        return self.frames / self.elapsed_s if self.elapsed_s > 0 else float("inf")

    def as_dict(self) -> dict:
        return {"output": str(self.output), "frames": self.frames, "pairs": self.pairs, "dropped": dict(self.dropped),
                "duration_s": self.duration_s, "output_bytes": self.output_bytes, "elapsed_s": self.elapsed_s,
                "frames_per_s": self.frames_per_s, "notes": list(self.notes)}

    def text(self) -> str:
        size = self.output_bytes
        speed = self.frames_per_s
        dropped = ", ".join(f"{k}: {v}" for k, v in sorted(self.dropped.items())) or "none"
        lines = [f"wrote {self.output}",
                 f"  frames {self.frames}, colour-depth pairs {self.pairs}, dropped {dropped}",
                 f"  duration {self.duration_s:.3f} s of data, output {size / 1e6:.1f} MB, "
                 f"{self.elapsed_s:.2f} s ({speed:.1f} frames/s)"]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)
