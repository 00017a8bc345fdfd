"""TUM text files, the one reader and writer: list files (rgb.txt, depth.txt, accelerometer.txt) and
trajectories (groundtruth.txt, estimates as `t tx ty tz qx qy qz qw`), read as associate.py does.

Commas and tabs count as spaces, empty lines and `#` lines are skipped. Stamps are kept exactly: the
decimal text becomes integer nanoseconds without going through a float. Every error names the file and
line, and stamps must strictly increase (a duplicate or a step back is an error, not silently sorted),
unless the caller reads an estimate whose stamps need not (`increasing=False`). Trajectories are written
with POSE_DIGITS decimals, by `write_poses` only (the converter's ground truth reads them back, and so
does `scenevggt eval`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import ROUND_HALF_EVEN, Decimal, InvalidOperation
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from data_schemas.atomic import AtomicOutput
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
              fps: float | None = None, exact: bool = False, increasing: bool = True) -> ListFile:
    """Read `timestamp <fields...>` lines. `fields` names the columns after the stamp (for messages).

    With `fps`, the first column is ignored and row i gets the time i / fps (for folders whose first column
    holds per-frame intervals instead of times). `exact`: a line with more columns is an error too (else
    they are ignored). `increasing=False` accepts repeated or unsorted stamps (kept in file order).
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
        if len(parts) < 1 + len(fields) or (exact and len(parts) > 1 + len(fields)):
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
        if previous is not None and increasing:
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


POSE_FIELDS = ("tx", "ty", "tz", "qx", "qy", "qz", "qw")
POSE_HEADER = "timestamp " + " ".join(POSE_FIELDS)
POSE_DIGITS = 9  # nanometres, and 1e-9 of a unit quaternion: below every tolerance a reader applies
MIN_QUATERNION_NORM = 1e-6


@dataclass(frozen=True)
class PoseList:
    """A TUM trajectory as read: stamps exact (ns and their text), values [N, 7] = tx ty tz qx qy qz qw."""

    path: Path
    stamps_ns: list[int]
    stamp_texts: list[str]
    values: np.ndarray
    lines: list[int]  # 1-based line of each pose
    header: list[str]

    @property
    def seconds(self) -> np.ndarray:
        """Stamps as float seconds, each parsed from its text (correctly rounded, not ns / 1e9)."""
        return np.array([float(t) for t in self.stamp_texts], dtype=np.float64)


def read_poses(path: Path, *, name: str | None = None, increasing: bool = True) -> PoseList:
    """Exactly `timestamp tx ty tz qx qy qz qw` per line, finite numbers and a non-zero quaternion."""
    shown = name or str(path)
    listing = read_list(Path(path), POSE_FIELDS, name=shown, exact=True, increasing=increasing)
    rows = []
    for entry in listing.entries:
        values = numbers(entry, shown)
        if float(np.linalg.norm(values[3:7])) < MIN_QUATERNION_NORM:
            raise InputError(f"{shown}:{entry.line}: quaternion qx qy qz qw has zero length, not a rotation")
        rows.append(values)
    return PoseList(Path(path), [e.stamp_ns for e in listing.entries], [e.stamp_text for e in listing.entries],
                    np.array(rows, dtype=np.float64).reshape(-1, 7), [e.line for e in listing.entries],
                    listing.header)


def pose_stamp(seconds: float | str) -> str:
    """A stamp as written: text is kept as it is (exact), a float gets POSE_DIGITS decimals."""
    return seconds if isinstance(seconds, str) else f"{float(seconds):.{POSE_DIGITS}f}"


def write_poses(path: Path, stamps: Sequence[float | str], positions: Iterable[Sequence[float]],
                quats_xyzw: Iterable[Sequence[float]], *, header: Sequence[str] = (POSE_HEADER,),
                force: bool = False) -> None:
    """Write a TUM trajectory atomically (temp file + rename); `header` lines are written after '# '."""
    out = AtomicOutput(path, force=force)
    try:
        with open(out.tmp_path, "w") as f:
            f.writelines(f"# {line}\n" for line in header)
            for stamp, p, q in zip(stamps, positions, quats_xyzw, strict=True):
                f.write(pose_stamp(stamp) + " " + " ".join(f"{float(v):.{POSE_DIGITS}f}" for v in (*p, *q)) + "\n")
        out.commit()
    except BaseException:
        out.discard()
        raise
