"""The free-seat rule on built cases, and how answers read."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import SeatAnswer
from scenevggt.memory.memory_object import MemoryObject
from scenevggt.semantics.describe import describe_seat, describe_seats
from scenevggt.semantics.ego import describe_direction, distance_and_bearing
from scenevggt.semantics.seats import SeatRule, occupancy_fraction, occupies, seat_answers

UP = np.array([0.0, 0.0, 1.0])
SEC = 1_000_000_000


def box_points(lo, hi, step=0.03):
    axes = [np.arange(a, b + 1e-9, step) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes), -1).reshape(-1, 3).astype(np.float32)


def chair_points(x=0.0, y=0.0):
    legs = [box_points((x + sx * 0.19 - 0.02, y + sy * 0.19 - 0.02, 0), (x + sx * 0.19 + 0.02, y + sy * 0.19 + 0.02, 0.42))
            for sx in (-1, 1) for sy in (-1, 1)]
    seat = box_points((x - 0.23, y - 0.23, 0.42), (x + 0.23, y + 0.23, 0.47))
    back = box_points((x + 0.19, y - 0.21, 0.6), (x + 0.23, y + 0.21, 0.93))
    return np.concatenate(legs + [seat, back])


def obj(oid, cls, pts, state="RECENT", conf=1.0, last_seen=10 * SEC):
    """A remembered object; a seat's top was seen when the seat was (tests/test_seat_top.py covers the rest)."""
    return MemoryObject(oid, cls, np.asarray(pts, np.float32), np.zeros((0, 3), np.float32), 0, last_seen, 0,
                        state=state, confidence=conf, seat_top_seen_ns=last_seen)


BAG_ON_SEAT = box_points((-0.05, -0.15, 0.48), (0.15, 0.15, 0.85))
BAG_ON_FLOOR = box_points((0.35, -0.15, 0.0), (0.6, 0.15, 0.35))
PERSON_STANDING = box_points((-0.15, 0.65, 0.0), (0.15, 0.95, 1.75))  # 0.8 m to the side


def test_bag_on_seat_occupies_bag_on_floor_or_person_beside_does_not():
    rule = SeatRule()
    chair = chair_points()
    assert occupancy_fraction(chair, BAG_ON_SEAT, UP, rule) == pytest.approx(1.0)
    assert occupies(chair, BAG_ON_SEAT, UP, rule)
    assert not occupies(chair, BAG_ON_FLOOR, UP, rule)
    assert not occupies(chair, PERSON_STANDING, UP, rule)


def test_chair_seen_only_around_its_sitter_is_occupied_by_contact():
    legs_only = box_points((-0.21, 0.17, 0.0), (-0.17, 0.21, 0.42))  # one front leg visible
    shins = box_points((-0.30, 0.05, 0.05), (-0.22, 0.2, 0.5))
    rule = SeatRule()
    assert occupancy_fraction(legs_only, shins, UP, rule) < rule.occupant_fraction
    assert occupies(legs_only, shins, UP, rule)


def test_seat_answers_status_order_distance_and_unknown():
    user = np.eye(4)
    user[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # looking along +x, z up
    user[:3, 3] = [-2.0, 0.0, 1.5]
    objects = [obj(1, "chair", chair_points(0, 0)), obj(2, "chair", chair_points(0, 1.0)),
               obj(3, "chair", chair_points(0, -1.0), last_seen=1 * SEC),  # not seen for 9 s
               obj(4, "backpack", BAG_ON_SEAT + np.array([0, 1.0, 0], np.float32)),
               obj(5, "chair", chair_points(0, 2.0), state="REMOVED"),
               obj(6, "handbag", BAG_ON_SEAT, conf=0.3)]  # decayed: probably gone, does not occupy
    answers = seat_answers(objects, user, UP, 10 * SEC, SeatRule(max_age_s=2.0))
    by_id = {a.seat_id: a for a in answers}
    assert set(by_id) == {1, 2, 3}
    assert by_id[1].status == "free" and by_id[2].status == "occupied" and by_id[2].occupant_ids == [4]
    assert by_id[3].status == "unknown"
    assert answers[0].seat_id == 1  # nearest first
    assert by_id[2].bearing_deg < 0  # chair at +y is on the user's left (camera x points to -y)
    untracked = [BAG_ON_SEAT.copy()]  # a bag detected but not tracked still takes chair 1
    by_id = {a.seat_id: a for a in seat_answers(objects, user, UP, 10 * SEC, SeatRule(), untracked)}
    assert by_id[1].status == "occupied" and by_id[1].occupant_ids == [0]


def test_distance_bearing_and_wording():
    T = np.eye(4)  # camera looks along +z, x to the right
    d, b = distance_and_bearing(T, np.array([1.0, 0.0, 1.0]))
    assert d == pytest.approx(np.sqrt(2)) and b == pytest.approx(45.0)
    assert distance_and_bearing(T, np.array([0.0, 0, -2]))[1] == pytest.approx(180.0)
    assert describe_direction(3.0) == "straight ahead"
    assert describe_direction(-20.0) == "ahead, 20 deg left"
    assert describe_direction(150.0) == "behind, 150 deg right"
    free = SeatAnswer(1, "chair", "free", (0, 0, 0), 2.3, -20.0)
    assert describe_seat(free) == "free chair 2.3 m ahead, 20 deg left"
    lines = describe_seats([SeatAnswer(2, "couch", "unknown", (0, 0, 0), 1.0, 0.0),
                            SeatAnswer(3, "chair", "occupied", (0, 0, 0), 0.5, 30.0, [9]), free])
    assert lines[0].startswith("free chair") and lines[1].startswith("occupied chair") and "unknown" in lines[2]
