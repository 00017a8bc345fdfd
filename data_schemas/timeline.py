"""The object / event / seat timeline of one recording, the one reader of those channels.

A replay output has it on its own channels (OUTPUT_TOPICS), a synthetic recording's ground truth on the
GT ones (GROUND_TRUTH_TOPICS); scoring, `scenevggt eval`, `diff` and `report` all read it through here.
Readers that walk a file once for several channels hand each message to `ObjectTimeline.take`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from . import topics as T
from .json_messages import decode_change_events, decode_object_states, decode_seat_answers
from .reader import DecodedMessage, McapFile
from .records import ChangeEvent, ObjectState, SeatAnswer


@dataclass(frozen=True)
class TimelineTopics:
    objects: str
    events: str
    seats: str

    def all(self) -> tuple[str, str, str]:
        return self.objects, self.events, self.seats


OUTPUT_TOPICS = TimelineTopics(T.OBJECT_STATES, T.CHANGE_EVENTS, T.SEATS)
GROUND_TRUTH_TOPICS = TimelineTopics(T.GT_OBJECTS, T.GT_EVENTS, T.GT_SEATS)


@dataclass
class ObjectTimeline:
    """Object lists and seat answers per message (log time, in file order), and every change event."""

    objects: list[tuple[int, list[ObjectState]]] = field(default_factory=list)
    events: list[ChangeEvent] = field(default_factory=list)
    seats: list[tuple[int, list[SeatAnswer]]] = field(default_factory=list)

    def take(self, msg: DecodedMessage, topics: TimelineTopics = OUTPUT_TOPICS) -> bool:
        """Add `msg` when it is on one of `topics`' channels; False (and nothing added) otherwise."""
        if msg.topic == topics.objects:
            self.objects.append((msg.log_time_ns, decode_object_states(msg.message)))
        elif msg.topic == topics.events:
            self.events.extend(decode_change_events(msg.message))
        elif msg.topic == topics.seats:
            self.seats.append((msg.log_time_ns, decode_seat_answers(msg.message)))
        else:
            return False
        return True

    def objects_by_time(self) -> dict[int, list[ObjectState]]:
        """{log time: object list} (a later message at the same time wins)."""
        return dict(self.objects)

    def seats_by_time(self) -> dict[int, list[SeatAnswer]]:
        return dict(self.seats)


def read_timeline(path: str | os.PathLike | McapFile, topics: TimelineTopics = OUTPUT_TOPICS) -> ObjectTimeline:
    """The timeline on `topics`; channels the file does not have stay empty."""
    file = path if isinstance(path, McapFile) else McapFile(path)
    have = file.topics()
    out = ObjectTimeline()
    wanted = [t for t in topics.all() if t in have]
    for msg in file.messages(wanted) if wanted else ():
        out.take(msg, topics)
    return out
