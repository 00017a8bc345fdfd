"""Read the seat answer in force at a time from a replay output's SEATS channel (the `seats` command's I/O)."""

from __future__ import annotations

import os
from dataclasses import dataclass

from data_schemas import topics as T
from data_schemas.json_messages import decode_seat_answers
from data_schemas.reader import McapFile
from data_schemas.records import SeatAnswer
from scenevggt.errors import InputError

from scenevggt.semantics.describe import describe_seats


@dataclass
class TimedSeatAnswer:
    log_time_ns: int
    start_ns: int  # the file's first message time, to say "at 12.3 s"
    seats: list[SeatAnswer]


def answer_at(path: str | os.PathLike, at_s: float | None = None, at_ns: int | None = None) -> TimedSeatAnswer:
    """The latest SEATS message at or before the requested time (the last one when no time is given)."""
    f = McapFile(path)
    if T.SEATS not in f.topics():
        raise InputError(f"{f.path}: no seat answers (channel {T.SEATS}); replay with a segmenter to make them")
    # the file's data span; the diagnostics channel is stamped with the wall clock, so it does not count
    spans = [(c.start_ns, c.end_ns) for c in f.channels() if c.topic != T.DIAGNOSTICS and c.start_ns is not None]
    start, end = min(a for a, _ in spans), max(b for _, b in spans)
    limit = at_ns if at_ns is not None else (None if at_s is None else start + int(round(at_s * 1e9)))
    if limit is not None and limit > end:
        when = f"--at {at_s:g} s" if at_s is not None else f"--at-ns {at_ns}"
        raise InputError(f"{f.path}: {when} is past the end of the file (its data ends at "
                         f"{(end - start) / 1e9:.1f} s)")
    best = None
    for msg in f.messages([T.SEATS]):
        if limit is not None and msg.log_time_ns > limit:
            break
        best = msg
    if best is None:
        when = f"{at_s} s" if at_s is not None else f"{at_ns} ns"
        raise InputError(f"{f.path}: no seat answer at or before {when} (the first is later)")
    return TimedSeatAnswer(best.log_time_ns, start, decode_seat_answers(best.message))


def format_answer(answer: TimedSeatAnswer, ahead_deg: float = 10.0) -> str:
    t = (answer.log_time_ns - answer.start_ns) / 1e9
    free = sum(1 for s in answer.seats if s.status == "free")
    head = f"at {t:.1f} s: {free} free seat{'s' if free != 1 else ''} of {len(answer.seats)} known"
    lines = describe_seats(answer.seats, ahead_deg)
    return "\n".join([head] + [f"  {line}" for line in lines]) if lines else head + " (no seats seen)"
