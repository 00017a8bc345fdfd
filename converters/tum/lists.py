"""TUM list files (rgb.txt, depth.txt, groundtruth.txt, accelerometer.txt), read as associate.py does.

Commas and tabs count as spaces, empty lines and `#` lines are skipped. Stamps are kept exactly: the
decimal text becomes integer nanoseconds without going through a float. Every error names the file and
line, and stamps must strictly increase (a duplicate or a step back is an error, not silently sorted).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import ROUND_HALF_EVEN, Decimal, InvalidOperation
from pathlib import Path

from data_schemas.errors import InputError

from ..image_files import read_bytes


@dataclass(frozen=True)
class ListEntry:
    stamp_ns: int
    stamp_text: str
    values: tuple[str, ...]  # the fields after the stamp
    line: int  # 1-based line number in the file


@dataclass(frozen=True)
class ListFile:
    path: Path
    entries: list[ListEntry]
    header: list[str]  # comment lines, without the leading '#'


def parse_stamp_ns(text: str) -> int:
    """Seconds as decimal text -> integer nanoseconds (exact up to 9 decimals, half-even beyond)."""
    value = Decimal(text)
    if not value.is_finite():
        raise InvalidOperation(text)
    return int(value.scaleb(9).to_integral_value(rounding=ROUND_HALF_EVEN))


def read_list(path: Path, fields: tuple[str, ...], *, name: str | None = None,
              fps: float | None = None) -> ListFile:
    """Read `timestamp <fields...>` lines. `fields` names the columns after the stamp (for messages).

    With `fps`, the first column is ignored and row i gets the time i / fps (for folders whose first column
    holds per-frame intervals instead of times).
    """
    shown = name or str(path)
    text = read_bytes(path, shown, expected="a TUM list file").decode("utf-8", errors="replace")
    expected = "timestamp " + " ".join(fields)
    rows: list[tuple[int, str, list[str]]] = []
    header: list[str] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.replace(",", " ").replace("\t", " ").strip()
        if not line:
            continue
        if line.startswith("#"):
            header.append(line[1:].strip())
            continue
        parts = line.split()
        if len(parts) < 1 + len(fields):
            raise InputError(f"{shown}:{number}: expected '{expected}', got {raw.strip()!r}")
        rows.append((number, raw, parts))
    entries: list[ListEntry] = []
    previous: ListEntry | None = None
    for index, (number, _raw, parts) in enumerate(rows):
        if fps is not None:
            stamp_ns = round(index * 1e9 / fps)
            entries.append(ListEntry(stamp_ns, f"{stamp_ns / 1e9:.9f}", tuple(parts[1:1 + len(fields)]), number))
            continue
        try:
            stamp = parse_stamp_ns(parts[0])
        except (InvalidOperation, ValueError):
            raise InputError(f"{shown}:{number}: timestamp {parts[0]!r} is not a number") from None
        entry = ListEntry(stamp, parts[0], tuple(parts[1:1 + len(fields)]), number)
        if previous is not None:
            if stamp == previous.stamp_ns:
                raise InputError(f"{shown}:{number}: duplicate timestamp {parts[0]} (also on line {previous.line})"
                                 f"{_intervals_hint(rows) if Path(path).name in FPS_LISTS else ''}")
            if stamp < previous.stamp_ns:
                raise InputError(f"{shown}:{number}: timestamp {parts[0]} is earlier than {previous.stamp_text} on "
                                 f"line {previous.line} (timestamps must increase)"
                                 f"{_intervals_hint(rows) if Path(path).name in FPS_LISTS else ''}")
        entries.append(entry)
        previous = entry
    return ListFile(path, entries, header)


FPS_LISTS = ("rgb.txt", "depth.txt")  # the lists whose times --fps rebuilds
MAX_INTERVAL_S = 10.0  # a first column whose every value is in (0, 10] s reads as intervals, not times


def _intervals_hint(rows: list[tuple[int, str, list[str]]]) -> str:
    """'; the column looks like per-frame intervals...' when every first-column value is a small positive number
    (said for rgb.txt / depth.txt, the lists --fps renumbers)."""
    values = []
    for _number, _raw, parts in rows:
        try:
            values.append(float(parts[0]))
        except ValueError:
            return ""
    if len(values) < 3 or not all(0.0 < v <= MAX_INTERVAL_S for v in values):
        return ""
    return (f"; the first column looks like per-frame intervals (all {len(values)} values between {min(values):g} "
            f"and {max(values):g} s), not times: pass --fps N to number the frames at N per second instead")


def numbers(entry: ListEntry, shown: str) -> list[float]:
    """The entry's fields as finite floats (GT and IMU rows)."""
    try:
        values = [float(v) for v in entry.values]
    except ValueError:
        raise InputError(f"{shown}:{entry.line}: expected numbers after the timestamp, got "
                         f"{' '.join(entry.values)!r}") from None
    if not all(v == v and abs(v) != float("inf") for v in values):
        raise InputError(f"{shown}:{entry.line}: non-finite value in {' '.join(entry.values)!r}")
    return values


def sequence_from_header(header: list[str]) -> str | None:
    """`# file: 'rgbd_dataset_freiburg1_xyz.bag'` -> 'freiburg1_xyz'."""
    for line in header:
        match = re.search(r"rgbd_dataset_([A-Za-z0-9_]+)\.bag", line)
        if match:
            return match.group(1)
    return None
