"""Re-identification that survives pose drift (issue 12): the gate widens with the camera's motion since the
object's points were last added (scenevggt/semantics/odometer.py), so a chair seen again after the camera
turned a full circle with a drifting yaw keeps its id; an object that really moved stays a new object."""

from __future__ import annotations

import numpy as np
import pytest

from box_scene import block_thing, chair, frame, intrinsics, look_at, run_semantic_blocks
from scenevggt.semantics.odometer import Odometer, drift_m

N = 10
K = intrinsics(320, 240)
HOME = look_at((0, 0, 0), (0, 0.75, 3.0))
CHAIR = chair(1, 0.0, 3.0)
YAW_DRIFT = 1.025  # the tracker reports 2.5 % more turning than the camera did: 9 degrees after a full turn


def _yawed(T: np.ndarray, deg: float) -> np.ndarray:
    a = np.radians(deg)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])  # about the world's y (down)
    out = T.copy()
    out[:3, :3] = R @ T[:3, :3]
    return out


def _turning(things, start_deg: float, end_deg: float):
    """A block whose camera turns from start to end; the reported pose carries the yaw drift."""
    def make(i, j):
        yaw = start_deg + (end_deg - start_deg) * (j + 1) / N
        return frame(i, things, _yawed(HOME, yaw), K, T_reported=_yawed(HOME, yaw * YAW_DRIFT))
    return make


def _full_turn(things_after):
    still = _turning([CHAIR], 0.0, 0.0)
    back = _turning(things_after, 360.0, 360.0)
    return [still, _turning([CHAIR], 0, 90), _turning([CHAIR], 90, 180), _turning([CHAIR], 180, 270),
            _turning(things_after, 270, 360), back, back]


def test_a_chair_seen_again_after_a_drifting_full_turn_keeps_its_id():
    r = run_semantic_blocks(_full_turn([CHAIR]), N)
    first = {o.object_id for o in r[0].objects}
    # the fault: the reported pose is 9 degrees off, so the chair's points land ~0.45 m from where they were
    seen = [o for o in r[-1].objects if o.state == "RECENT"]
    assert len(first) == 1 and len(seen) == 1
    assert seen[0].object_id in first, [(o.object_id, o.state, o.position) for o in r[-1].objects]
    assert not [e for res in r for e in res.events if e.kind in ("appeared", "removed") and res is not r[0]]


def test_a_bag_that_really_moved_after_the_turn_is_not_taken_for_the_old_one():
    bag_before = block_thing("backpack", 2, (0.0, 0.5, 3.0), (0.3, 0.4, 0.25))
    bag_after = block_thing("backpack", 2, (1.3, 0.5, 3.0), (0.3, 0.4, 0.25))  # 1.3 m to the side
    blocks = [_turning([bag_before], 0, 0)] + _full_turn([bag_after])[1:]
    blocks[1:4] = [_turning([bag_before], a, a + 90) for a in (0, 90, 180)]
    r = run_semantic_blocks(blocks, N)
    ids = {o.object_id for res in r for o in res.objects}
    assert len(ids) == 2  # the moved bag is a new object, not the old id stretched across 1.3 m


def test_the_odometer_measures_path_and_turning_since_a_time():
    odo = Odometer()
    poses = [_yawed(HOME, a) for a in (0, 10, 20, 30)]
    for k, T in enumerate(poses):
        T[:3, 3] = [0.5 * k, 0, 0]
    odo.add([1, 2, 3, 4], np.stack(poses))
    odo.add([3, 4], np.stack(poses[2:]))  # keyframes repeat: ignored
    assert odo.since(2) == pytest.approx((1.0, 20.0))
    assert odo.since(0) == pytest.approx((1.5, 30.0))  # before the first frame: from the first
    odo.forget(3)
    assert odo.ts == [3, 4] and odo.since(3) == pytest.approx((0.5, 10.0))
    assert drift_m(10.0, 360.0, 3.0, 0.02, 0.02) == pytest.approx(0.2 + 3.0 * np.tan(np.radians(7.2)))
