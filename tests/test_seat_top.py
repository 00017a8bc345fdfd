"""A seat is "free" only when its top was seen unoccluded recently (scenevggt/semantics/seat_top.py).

The fault (issue 12, the realistic scene's chair 6): a back-row chair whose seat is hidden behind a front
chair shows only the top of its back; the handbag on its seat is never seen, so no occupant takes it and
the occupancy rule alone answers "free". Rebuilt on the tiny ray-cast scene (tests/box_scene.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from box_scene import FLOOR_Y, block_thing, chair, frame, intrinsics, look_at, run_semantic_blocks
from data_schemas.camera import DepthTolerance
from scenevggt.memory.memory_object import MemoryObject
from scenevggt.semantics.seat_top import seat_plane, seat_top_samples, seat_top_seen_share
from scenevggt.semantics.seats import SeatRule, seat_answers

N = 10
K = intrinsics(320, 240)
EYE_LOOKING_DOWN = look_at((0, 0, 0), (0, 0.75, 3.2))  # 1.2 m above the floor, pitched down 13 degrees
FRONT, BACK, SIDE = chair(1, 0.0, 2.5), chair(2, 0.0, 3.3), chair(3, 0.9, 2.5)
SEAT_Y = FLOOR_Y - 0.5  # the box-scene chair's seat top (y down)
HANDBAG_ON_BACK = block_thing("handbag", 4, (0.0, SEAT_Y - 0.13, 3.28), (0.25, 0.26, 0.22))
TOL = DepthTolerance(0.02, 0.01)


def test_a_back_row_chair_seen_only_by_its_back_is_not_free():
    things = [FRONT, BACK, SIDE, HANDBAG_ON_BACK]
    f = frame(0, things, EYE_LOOKING_DOWN, K)
    assert (f.instance_ids == 4).sum() == 0 and 100 < (f.instance_ids == 2).sum() < 600  # the fault: bag hidden

    def view(i, j):
        return frame(i, things, EYE_LOOKING_DOWN, K)

    r = run_semantic_blocks([view, view, view], N)
    status = {s.seat_id: s.status for s in r[-1].seats}
    chairs = {o.object_id: o for o in r[-1].objects}
    assert len(status) == 3 and all(o.class_name == "chair" for o in chairs.values())
    back = max(chairs, key=lambda i: chairs[i].position[2])  # the farthest chair
    assert status[back] == "unknown"  # main's rule said "free": a seat with a handbag on it
    assert sorted(s for i, s in status.items() if i != back) == ["free", "free"]  # both seen: still free


def _chair_points(step=0.02):
    """Surface points of the box-scene chair at the origin, as a camera in front and above sees them (seat top
    and front, back rest front, legs)."""
    def face(lo, hi):
        axes = [np.arange(a, b + 1e-9, step) if b > a else np.array([a]) for a, b in zip(lo, hi)]
        return np.stack(np.meshgrid(*axes), -1).reshape(-1, 3)
    seat = face((-0.225, SEAT_Y, -0.225), (0.225, SEAT_Y, 0.185))
    front = face((-0.225, SEAT_Y, -0.225), (0.225, SEAT_Y + 0.05, -0.225))
    back = face((-0.225, SEAT_Y - 0.5, 0.185), (0.225, SEAT_Y - 0.05, 0.185))
    legs = [face((x, SEAT_Y + 0.05, -0.225), (x + 0.04, FLOOR_Y, -0.225)) for x in (-0.225, 0.185)]
    return np.concatenate([seat, front, back] + legs)


UP_TILTED = np.array([0.0, -np.cos(np.radians(13)), np.sin(np.radians(13))])  # the camera-pitch bias of world_up


@pytest.mark.parametrize("up", [np.array([0.0, -1.0, 0.0]), UP_TILTED])
def test_the_seat_surface_is_found_under_a_tilted_up_and_a_back_alone_has_none(up):
    pts = _chair_points()
    normal, d, inliers = seat_plane(pts, up, SeatRule())
    assert abs(normal @ np.array([0.0, -1.0, 0.0])) > np.cos(np.radians(3))  # the true up, not the biased one
    assert np.allclose(inliers[:, 1], SEAT_Y, atol=0.025)
    samples, _ = seat_top_samples(pts, up, SeatRule())
    assert len(samples) == 9 and np.allclose(samples[:, 1], SEAT_Y - 0.05, atol=0.02)  # 5 cm above the seat
    assert np.abs(samples[:, [0, 2]]).max() < 0.13  # the footprint's central half
    back_only = pts[pts[:, 2] > 0.18]
    assert seat_top_samples(back_only, up, SeatRule()) is None


def test_the_seat_top_is_seen_when_bare_and_not_under_a_bag_nor_from_below():
    at = np.array([0.0, 0.0, 3.0])
    samples, normal = seat_top_samples(_chair_points() + at, np.array([0.0, -1.0, 0.0]), SeatRule())
    bare = chair(1, 0.0, 3.0)
    bag = block_thing("handbag", 2, (0.0, SEAT_Y - 0.13, 2.98), (0.25, 0.26, 0.22))
    depth_bare = frame(0, [bare], EYE_LOOKING_DOWN, K).depth
    depth_bag = frame(0, [bare, bag], EYE_LOOKING_DOWN, K).depth
    assert seat_top_seen_share(samples, normal, EYE_LOOKING_DOWN, K, depth_bare, TOL, SeatRule()) == 1.0
    assert seat_top_seen_share(samples, normal, EYE_LOOKING_DOWN, K, depth_bag, TOL, SeatRule()) < 0.4
    low = look_at((0, FLOOR_Y - 0.3, 0), (0, SEAT_Y, 3.0))  # a camera 0.3 m above the floor looks up at it
    depth_low = frame(0, [bare], low, K).depth
    assert seat_top_seen_share(samples, normal, low, K, depth_low, TOL, SeatRule()) == 0.0


def test_free_needs_the_seat_top_seen_within_max_age():
    sec = 1_000_000_000
    user = np.eye(4)
    pts = (_chair_points() + np.array([0.0, 0.0, 3.0])).astype(np.float32)

    def seat(oid, top_seen):
        return MemoryObject(oid, "chair", pts + np.float32(oid), np.zeros((0, 3), np.float32), 0, 10 * sec, 0,
                            seat_top_seen_ns=top_seen)

    seats = [seat(1, 9 * sec), seat(2, 5 * sec), seat(3, None)]
    status = {a.seat_id: a.status for a in seat_answers(seats, user, np.array([0.0, -1.0, 0.0]), 10 * sec,
                                                         SeatRule(max_age_s=2.0))}
    assert status == {1: "free", 2: "unknown", 3: "unknown"}
    status = {a.seat_id: a.status for a in seat_answers(seats, user, np.array([0.0, -1.0, 0.0]), 10 * sec,
                                                         SeatRule(max_age_s=2.0, require_seen_top=False))}
    assert status == {1: "free", 2: "free", 3: "free"}
