"""The story, in normalised time u = frame / frames (so it stretches with --frames).

  u 0.00-0.19  the camera looks at the six chairs (walking slowly towards them)
  u 0.19-0.45  it turns left by 85 deg towards the table; the chairs leave the view at about u = 0.34
  u 0.45-0.59  it looks at the table
  u 0.59-0.85  it turns back; the chairs are in view again from about u = 0.70
  u 0.85-1.00  it looks at the chairs again
  u = 0.47     the person on chair 1 (id 7) leaves the room           -> event 'removed'
  u = 0.55     the backpack (id 9) is moved from chair 3 to chair 4    -> event 'moved'

A change takes effect at the first frame index k >= u * frames (k >= 1); that frame's time is the event
time. With too few frames for k to exist the change does not happen in the recording.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import scene as S

PERSON_LEAVES_U = 0.47
BACKPACK_MOVES_U = 0.55
BACKPACK_FROM_CHAIR = 3
BACKPACK_TO_CHAIR = 4

# who sits / lies on which chair before any change
INITIAL_SEATING: dict[int, int] = {S.PERSON_LEAVING: 1, S.PERSON_STAYING: 5, S.BACKPACK: BACKPACK_FROM_CHAIR,
                                   S.HANDBAG: 6}


def change_frame(u: float, frames: int) -> int | None:
    k = max(1, math.ceil(u * frames - 1e-9))
    return k if k < frames else None


@dataclass(frozen=True)
class SceneState:
    """Which objects exist and where, at one frame. `key` identifies the geometry (for caching)."""

    person_left: bool
    backpack_moved: bool

    @property
    def key(self) -> tuple[bool, bool]:
        return (self.person_left, self.backpack_moved)

    def seating(self) -> dict[int, int]:
        """occupant id -> chair id, for the occupants present now."""
        seats = dict(INITIAL_SEATING)
        if self.person_left:
            del seats[S.PERSON_LEAVING]
        if self.backpack_moved:
            seats[S.BACKPACK] = BACKPACK_TO_CHAIR
        return seats

    def placements(self) -> dict[int, tuple[float, float, float]]:
        """object id -> world position of its origin, for every object present now."""
        where = {cid: pos for cid, pos in S.CHAIR_POSITIONS.items()}
        where[S.TABLE] = S.TABLE_POSITION
        where[S.LAPTOP] = S.TABLE_POSITION
        for occupant, chair_id in self.seating().items():
            where[occupant] = S.CHAIR_POSITIONS[chair_id]
        return dict(sorted(where.items()))


@dataclass(frozen=True)
class Timeline:
    frames: int

    @property
    def person_leaves_frame(self) -> int | None:
        return change_frame(PERSON_LEAVES_U, self.frames)

    @property
    def backpack_moves_frame(self) -> int | None:
        return change_frame(BACKPACK_MOVES_U, self.frames)

    def state_at(self, index: int) -> SceneState:
        p, b = self.person_leaves_frame, self.backpack_moves_frame
        return SceneState(p is not None and index >= p, b is not None and index >= b)
