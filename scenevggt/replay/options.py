"""What a replay reads and writes, apart from the pipeline config (which is recorded in the output too).

Time bounds: a plain number is seconds from the recording's first colour frame (`2.5`, `2.5s`,
`2500000000ns`); a leading `@` makes it an absolute log time (`@1305031102.5`, `@1305031102500000000ns`).
The range is half-open, `[start, end)`, like `mcap`'s `starting_at` / `ending_before`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from data_schemas import topics as T
from data_schemas.outputs import OUTPUT_TOPICS
from scenevggt.errors import ConfigError

# short names for `--no-output NAME`
OUTPUT_NAMES: dict[str, tuple[str, ...]] = {
    "tf": (T.TF, T.TF_STATIC, T.TF_GROUNDTRUTH),
    "pose": (T.POSE_RAW, T.POSE_SMOOTHED, T.POSE_FINAL),
    "trajectory": (T.TRAJECTORY_RAW, T.TRAJECTORY_SMOOTHED, T.TRAJECTORY_GT, T.TRAJECTORY_FINAL, T.POSE_ERROR),
    "instances": (T.OUT_INSTANCE_IMAGE,),
    "map": (T.MAP_POINTS, T.MAP_ACCUMULATED),
    "objects": (T.OBJECTS_SCENE,),
    "states": (T.OBJECT_STATES,),
    "events": (T.CHANGE_EVENTS,),
    "seats": (T.SEATS,),
    "diagnostics": (T.DIAGNOSTICS,),
}

_BOUND = re.compile(r"^(@?)\s*([0-9]+(?:\.[0-9]*)?|\.[0-9]+)\s*(ns|s)?$")


@dataclass(frozen=True)
class TimeBound:
    value_ns: int
    absolute: bool

    def resolve(self, first_ns: int) -> int:
        return self.value_ns if self.absolute else first_ns + self.value_ns

    def __str__(self) -> str:
        return f"{'@' if self.absolute else '+'}{self.value_ns}ns"


def parse_time_bound(text: str) -> TimeBound:
    m = _BOUND.match(text.strip())
    if not m:
        raise ConfigError(f"time bound {text!r}: expected seconds (2.5, 2.5s), nanoseconds (2500000000ns), "
                          f"or an absolute time with a leading @ (@1305031102.5)")
    absolute, number, unit = m.group(1) == "@", m.group(2), m.group(3) or "s"
    if unit == "ns":
        if "." in number:
            raise ConfigError(f"time bound {text!r}: nanoseconds must be an integer")
        value = int(number)
    else:
        whole, _, frac = number.partition(".")
        value = int(whole or 0) * 1_000_000_000 + int((frac + "0" * 9)[:9] or 0)
    return TimeBound(value, absolute)


def output_topics(disabled: list[str] | tuple[str, ...] = ()) -> frozenset[str]:
    topics = set(OUTPUT_TOPICS)
    for name in disabled:
        if name not in OUTPUT_NAMES:
            raise ConfigError(f"--no-output {name!r}: expected one of {', '.join(OUTPUT_NAMES)}")
        topics -= set(OUTPUT_NAMES[name])
    return frozenset(topics)


@dataclass(frozen=True)
class ReplayOptions:
    rate: float = 0.0  # 1 = recorded timing, R = R times faster, 0 = as fast as possible
    start: TimeBound | None = None
    end: TimeBound | None = None
    every: int = 1  # feed every N-th colour frame
    load_depth: bool = True  # feed recorded depth to the pipeline
    load_instances: bool = True  # feed recorded instance masks to the pipeline
    outputs: frozenset[str] = field(default_factory=lambda: frozenset(OUTPUT_TOPICS))
    with_input: bool = False  # copy colour images + calibration into the output, for Foxglove
    force: bool = False
    compression: str = "lz4"
    progress: bool = True

    def validate(self) -> None:
        if not 0 <= self.rate < float("inf"):  # NaN fails this too
            raise ConfigError(f"--rate must be a finite number >= 0 (0 = as fast as possible), got {self.rate}")
        if self.every < 1:
            raise ConfigError(f"--every must be >= 1, got {self.every}")
        if self.compression not in ("lz4", "zstd", "none"):
            raise ConfigError(f"compression must be lz4, zstd or none, got {self.compression!r}")

    def describe(self) -> dict[str, str]:
        """For the output metadata (everything here except `force` / `progress` shapes the output)."""
        return {
            "rate": repr(float(self.rate)),
            "start": str(self.start) if self.start else "",
            "end": str(self.end) if self.end else "",
            "every": str(self.every),
            "load_depth": str(self.load_depth).lower(),
            "load_instances": str(self.load_instances).lower(),
            "outputs": ",".join(sorted(self.outputs)),
            "with_input": str(self.with_input).lower(),
            "compression": self.compression,
            "pacing_clock": "log_time of colour frames, scheduled on time.monotonic_ns",
        }
