"""The free-seat query: chairs, couches and benches not occupied by a person or a bag.

The 3D rule (gravity-aligned, so it needs the world's up direction): an occupant occupies a seat when at
least `occupant_fraction` of its points lie in the seat's column — inside the seat's horizontal
footprint (grown by `seat_margin_m`), above the seat's lower part (legs: the lowest `min_height_fraction`
of its height) and below its top plus `headroom_m`. So a bag on the seat or a sitting person counts; a
bag on the floor beside it or a person standing next to it does not. A seat not observed within
`max_age_s` of the query time is "unknown": we cannot claim it is still free.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from data_schemas.records import SeatAnswer
from scenevggt.memory.memory_object import REMOVED, MemoryObject

from .ego import distance_and_bearing


@dataclass
class SeatRule:
    seat_classes: list[str] = field(default_factory=lambda: ["chair", "couch", "bench"])
    occupant_classes: list[str] = field(default_factory=lambda: ["person", "backpack", "handbag", "suitcase"])
    occupant_fraction: float = 0.2
    margin_m: float = 0.05
    headroom_m: float = 1.0
    min_height_fraction: float = 0.3
    max_age_s: float = 2.0
    quantile: float = 0.02


def gravity_basis(up: np.ndarray) -> np.ndarray:
    """Rows (e1, e2, up): two horizontal axes and up, orthonormal."""
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(up, helper)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(up, e1), up])


def occupancy_fraction(seat_points: np.ndarray, occupant_points: np.ndarray, up: np.ndarray, rule: SeatRule) -> float:
    """Share of the occupant's points inside the seat's column (see module docstring)."""
    if len(seat_points) == 0 or len(occupant_points) == 0:
        return 0.0
    basis = gravity_basis(up)
    s = np.asarray(seat_points, np.float64) @ basis.T
    o = np.asarray(occupant_points, np.float64) @ basis.T
    q = rule.quantile
    lo, hi = np.quantile(s, [q, 1 - q], axis=0) if q > 0 else (s.min(axis=0), s.max(axis=0))
    h_floor = lo[2] + rule.min_height_fraction * (hi[2] - lo[2])
    inside = ((o[:, 0] >= lo[0] - rule.margin_m) & (o[:, 0] <= hi[0] + rule.margin_m)
              & (o[:, 1] >= lo[1] - rule.margin_m) & (o[:, 1] <= hi[1] + rule.margin_m)
              & (o[:, 2] >= h_floor) & (o[:, 2] <= hi[2] + rule.headroom_m))
    return float(inside.mean())


def seat_answers(objects: list[MemoryObject], T_user: np.ndarray, up: np.ndarray, now_ns: int,
                 rule: SeatRule) -> list[SeatAnswer]:
    """Every remembered seat with free / occupied / unknown, distance and bearing from the user; nearest first."""
    seats = [o for o in objects if o.class_name in rule.seat_classes and o.state != REMOVED]
    occupants = [o for o in objects if o.class_name in rule.occupant_classes and o.state != REMOVED]
    answers = []
    for seat in seats:
        occ = [o.object_id for o in occupants
               if occupancy_fraction(seat.points, o.points, up, rule) >= rule.occupant_fraction]
        recent = (now_ns - seat.last_seen_ns) <= rule.max_age_s * 1e9
        status = "occupied" if occ and recent else ("free" if recent else "unknown")
        pos = seat.position
        dist, bearing = distance_and_bearing(T_user, pos)
        answers.append(SeatAnswer(seat.object_id, seat.class_name, status, tuple(float(x) for x in pos), dist,
                                  bearing, occ))
    answers.sort(key=lambda a: (a.distance_m, a.seat_id))
    return answers
