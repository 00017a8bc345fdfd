"""The free-seat query: chairs, couches and benches not occupied by a person or a bag.

The 3D rule (gravity-aligned, so it needs the world's up direction): an occupant occupies a seat when at
least `occupant_fraction` of its points lie in the seat's column — inside the seat's horizontal
footprint (grown by `seat_margin_m`), above the seat's lower part (legs: the lowest `min_height_fraction`
of its height) and below its top plus `headroom_m`. So a bag on the seat or a sitting person counts; a
bag on the floor beside it or a person standing next to it does not. A second test covers seats seen
only around their occupant (a chair hidden by the person on it shows just its legs, whose footprint
is too small for the column test): the seat is occupied when at least `contact_fraction` of the seat's
points lie within `contact_m` of the occupant's points. A seat not observed within
`max_age_s` of the query time is "unknown": we cannot claim it is still free. Nor is a seat "free" whose
top (seat_top.py) was not seen unoccluded within `max_age_s`: what sits on a seat hidden behind a front
chair was never seen, so no occupant says it is taken; such a seat is "unknown" (`require_seen_top`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from data_schemas.records import SeatAnswer, vec3
from scenevggt.memory.memory_object import REMOVED, MemoryObject

from .ego import distance_and_bearing


@dataclass
class SeatRule:
    """The free-seat rule; also the config section [semantics.seats]."""

    seat_classes: list[str] = field(default_factory=lambda: ["chair", "couch", "bench"])
    occupant_classes: list[str] = field(default_factory=lambda: ["person", "backpack", "handbag", "suitcase"])
    occupant_fraction: float = 0.2  # share of an occupant's points inside the seat's column that occupies it
    margin_m: float = 0.05  # the seat footprint grows by this before the test
    headroom_m: float = 1.0  # how far above the seat's top an occupant's points may reach
    min_height_fraction: float = 0.3  # the seat's lowest share of its height (legs) is not part of the column
    max_age_s: float = 2.0  # a seat not observed within this time is "unknown"
    quantile: float = 0.02  # boxes span the [q, 1-q] quantiles (the pipeline sets semantics.box_quantile)
    contact_m: float = 0.1  # contact test: seat points this close to an occupant ...
    contact_fraction: float = 0.5  # ... making up this share of the seat's points occupy it
    occupant_min_confidence: float = 0.5  # a remembered occupant decayed to this or below is probably gone
    # "free" needs the seat top seen unoccluded within max_age_s (seat_top.py); False: the seat seen at all
    require_seen_top: bool = True
    top_samples: int = 3  # seat-top samples per horizontal axis ...
    top_inner_fraction: float = 0.5  # ... over this central share of the footprint (a back rest sits at its edge)
    top_layer_m: float = 0.05  # the surface seen there must lie within this of the seat height
    top_plane_m: float = 0.02  # the seat surface: the plane holding most seat points within this ...
    top_max_tilt_deg: float = 35.0  # ... tilted at most this from the estimated up (which the camera pitch biases)
    top_min_points: int = 15  # ... and at least this many of them (of up to 512 tested)
    top_min_extent_m: float = 0.08  # seat-surface points spanning less than this both ways are no seat top
    top_visible_share: float = 0.5  # the top is seen when this share of its samples with a depth is ...
    top_min_seen: int = 3  # ... and at least this many samples are


def gravity_basis(up: np.ndarray) -> np.ndarray:
    """Rows (e1, e2, up): two horizontal axes and up, orthonormal."""
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    helper = (1.0, 0.0, 0.0) if abs(up[0]) < 0.9 else (0.0, 1.0, 0.0)
    e1 = _cross(up, helper)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, _cross(up, e1), up])


def _cross(a: np.ndarray | Sequence[float], b: np.ndarray | Sequence[float]) -> np.ndarray:
    """a x b of two 3-vectors (np.cross's own arithmetic, without its overhead: the seat-top search asks often)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class _Cloud:
    """One object's points and what the pair tests ask of them, each computed once per query: a seat or an
    occupant meets every other object of the query."""

    def __init__(self, points: np.ndarray, basis: np.ndarray) -> None:
        self.points = np.asarray(points)
        self.basis = basis
        self.lo = self.points.min(axis=0) if len(self.points) else None
        self.hi = self.points.max(axis=0) if len(self.points) else None
        self._gravity: np.ndarray | None = None
        self._column: tuple[np.ndarray, np.ndarray, float] | None = None
        self._tree: Any = None  # scipy's cKDTree, built on the first nearest-point question

    def gravity(self) -> np.ndarray:
        """The points in the gravity basis (gravity_basis rows)."""
        if self._gravity is None:
            self._gravity = np.asarray(self.points, np.float64) @ self.basis.T
        return self._gravity

    def column(self, rule: SeatRule) -> tuple[np.ndarray, np.ndarray, float]:
        """As a seat: its [q, 1-q] box in the gravity basis and the height its legs end at."""
        if self._column is None:
            g, q = self.gravity(), rule.quantile
            lo, hi = np.quantile(g, [q, 1 - q], axis=0) if q > 0 else (g.min(axis=0), g.max(axis=0))
            self._column = (lo, hi, float(lo[2] + rule.min_height_fraction * (hi[2] - lo[2])))
        return self._column

    def within(self, points: np.ndarray, radius_m: float) -> np.ndarray:
        """Which points lie within `radius_m` of this cloud's nearest point (a k-d tree built once; the search
        stops at the radius)."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(np.asarray(self.points, np.float64))
        d = self._tree.query(np.asarray(points, np.float64), k=1, distance_upper_bound=np.nextafter(radius_m, np.inf))[0]
        return d <= radius_m


def _column_share(seat: _Cloud, occupant: _Cloud, rule: SeatRule) -> float:
    lo, hi, h_floor = seat.column(rule)
    o = occupant.gravity()
    inside = ((o[:, 0] >= lo[0] - rule.margin_m) & (o[:, 0] <= hi[0] + rule.margin_m)
              & (o[:, 1] >= lo[1] - rule.margin_m) & (o[:, 1] <= hi[1] + rule.margin_m)
              & (o[:, 2] >= h_floor) & (o[:, 2] <= hi[2] + rule.headroom_m))
    return float(inside.mean())


def _contact_share(seat: _Cloud, occupant: _Cloud, radius_m: float) -> float:
    return float(occupant.within(_thin(seat.points, 1024), radius_m).mean())


def _occupies(seat: _Cloud, occupant: _Cloud, rule: SeatRule) -> bool:
    if len(seat.points) == 0 or len(occupant.points) == 0:
        return False
    return (_column_share(seat, occupant, rule) >= rule.occupant_fraction
            or _contact_share(seat, occupant, rule.contact_m) >= rule.contact_fraction)


def occupancy_fraction(seat_points: np.ndarray, occupant_points: np.ndarray, up: np.ndarray, rule: SeatRule) -> float:
    """Share of the occupant's points inside the seat's column (see module docstring)."""
    if len(seat_points) == 0 or len(occupant_points) == 0:
        return 0.0
    basis = gravity_basis(up)
    return _column_share(_Cloud(seat_points, basis), _Cloud(occupant_points, basis), rule)


def contact_fraction(seat_points: np.ndarray, occupant_points: np.ndarray, radius_m: float) -> float:
    """Share of the seat's points within `radius_m` of the occupant's nearest point."""
    if len(seat_points) == 0 or len(occupant_points) == 0:
        return 0.0
    basis = np.eye(3)
    return _contact_share(_Cloud(seat_points, basis), _Cloud(occupant_points, basis), radius_m)


def _thin(points: np.ndarray, n: int) -> np.ndarray:
    """Every k-th point down to about n (deterministic): shares do not need every point."""
    step = max(1, len(points) // n)
    return np.asarray(points)[::step]


def occupies(seat_points: np.ndarray, occupant_points: np.ndarray, up: np.ndarray, rule: SeatRule) -> bool:
    """The documented rule: column test or contact test (module docstring)."""
    basis = gravity_basis(up)
    return _occupies(_Cloud(seat_points, basis), _Cloud(occupant_points, basis), rule)


def _near(a: _Cloud, b: _Cloud, slack_m: float = 0.3) -> bool:
    """Cheap pre-test: the boxes come within `slack_m` (most seat/occupant pairs are far apart)."""
    if a.lo is None or b.lo is None:
        return False
    return bool(np.all(a.lo - slack_m <= b.hi) and np.all(b.lo - slack_m <= a.hi))


def seat_answers(objects: list[MemoryObject], T_user: np.ndarray, up: np.ndarray, now_ns: int,
                 rule: SeatRule, untracked_occupants: Sequence[np.ndarray] = ()) -> list[SeatAnswer]:
    """Every remembered seat with free / occupied / unknown, distance and bearing from the user; nearest first.

    Occupants are the remembered person / bag objects (not REMOVED, confidence above
    `occupant_min_confidence`) and, as id 0, the point sets of occupant-class detections that got no id
    in the latest frame (a bag seen but not yet tracked still takes the seat)."""
    seats = [o for o in objects if o.class_name in rule.seat_classes and o.state != REMOVED]
    basis = gravity_basis(up)
    occupants = [(o.object_id, _Cloud(o.points, basis)) for o in objects if o.class_name in rule.occupant_classes
                 and o.state != REMOVED and o.confidence > rule.occupant_min_confidence]
    occupants += [(0, _Cloud(p, basis)) for p in untracked_occupants if len(p)]
    answers = []
    for seat in seats:
        cloud = _Cloud(seat.points, basis)
        occ = [oid for oid, pts in occupants if _near(cloud, pts) and _occupies(cloud, pts, rule)]
        recent = (now_ns - seat.last_seen_ns) <= rule.max_age_s * 1e9
        top_seen = not rule.require_seen_top or (seat.seat_top_seen_ns is not None
                                                 and (now_ns - seat.seat_top_seen_ns) <= rule.max_age_s * 1e9)
        status = "occupied" if occ and recent else ("free" if recent and top_seen else "unknown")
        pos = seat.position
        dist, bearing = distance_and_bearing(T_user, pos)
        answers.append(SeatAnswer(seat.object_id, seat.class_name, status, vec3(pos), dist,
                                  bearing, sorted(set(occ))))
    answers.sort(key=lambda a: (a.distance_m, a.seat_id))
    return answers
