"""Object memory: the state machine on scripted visibility, capped point sets, moved pairing, aliases."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from scenevggt.memory.change_detector import DecayRules, FrameView, pair_moved, update_unobserved
from scenevggt.memory.object_memory import ObjectMemory
from scenevggt.memory.point_cap import capped_union, seeded_rng
from scenevggt.memory.visibility import object_visibility

K = CameraIntrinsics(80, 60, 60.0, 60.0, 39.5, 29.5)
T_LOOK = np.eye(4)  # camera at the origin looking along +z


def cube(centre, half=0.2, n=10):
    g = np.linspace(-half, half, n)
    pts = np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3) + np.asarray(centre, float)
    return pts.astype(np.float32)


def view(depth_value: float, T=T_LOOK, labels=None, classes=None, t=0) -> FrameView:
    return FrameView(t, T, K, np.full((60, 80), depth_value, np.float32), labels, classes)


def memory_with(obj_class="backpack", centre=(0, 0, 3.0)):
    mem = ObjectMemory(seed=0, max_points=4096, max_medians=64, max_objects=16)
    obj = mem.create(obj_class, cube(centre), np.array([centre], np.float32), 0, 0, 0)
    return mem, obj


def looking_away() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]])  # 180 deg about y: looks along -z
    return T


def test_visibility_projection_front_bounds_and_depth_test():
    pts = cube((0, 0, 3.0))
    vis = object_visibility(pts, T_LOOK, K, np.full((60, 80), 5.0, np.float32), 0.001)
    assert vis.in_view == len(pts) and vis.visible == len(pts) and vis.f_vis == 1.0
    occluded = object_visibility(pts, T_LOOK, K, np.full((60, 80), 1.0, np.float32), 0.001)
    assert occluded.in_view == len(pts) and occluded.visible == 0
    behind = object_visibility(pts, looking_away(), K, np.full((60, 80), 5.0, np.float32), 0.001)
    assert behind.in_view == 0
    nan = object_visibility(pts, T_LOOK, K, np.full((60, 80), np.nan, np.float32), 0.001)
    assert nan.visible == 0  # no observed depth: cannot confirm


def test_occluded_object_does_not_decay():
    mem, obj = memory_with()
    events = update_unobserved(mem, set(), [view(1.0)] * 10, DecayRules(), 100)
    assert obj.state == "RETAINED" and obj.confidence == 1.0
    assert [e.kind for e in events] == ["left_view"] and events[0].detail == "occluded"


def test_out_of_view_object_is_retained_without_penalty():
    mem, obj = memory_with()
    events = update_unobserved(mem, set(), [view(5.0, looking_away())] * 10, DecayRules(), 100)
    assert obj.state == "RETAINED" and obj.confidence == 1.0 and events[0].detail == "out of view"


def test_in_view_and_missing_decays_to_removed_per_frame_and_per_block():
    mem, obj = memory_with()
    events = update_unobserved(mem, set(), [view(5.0)] * 5, DecayRules(eta=0.1), 100)
    assert obj.state == "RETAINED" and obj.confidence == pytest.approx(0.5)
    events = update_unobserved(mem, set(), [view(5.0)] * 5, DecayRules(eta=0.1), 200)
    assert obj.state == "REMOVED" and obj.confidence == 0.0 and obj.removed_ns == 200
    assert [e.kind for e in events] == ["removed"]
    mem, obj = memory_with()  # the authors' variant: once per block
    for block in range(9):
        update_unobserved(mem, set(), [view(5.0)] * 10, DecayRules(eta=0.1, decay_unit="block"), block)
    assert obj.state == "RETAINED" and obj.confidence == pytest.approx(0.1)
    update_unobserved(mem, set(), [view(5.0)] * 10, DecayRules(eta=0.1, decay_unit="block"), 10)
    assert obj.state == "REMOVED"


def test_observed_object_is_left_alone_and_removed_stays_removed():
    mem, obj = memory_with()
    assert update_unobserved(mem, {obj.object_id}, [view(5.0)] * 10, DecayRules(), 1) == []
    assert obj.state == "RECENT" and obj.confidence == 1.0
    obj.state, obj.confidence, obj.removed_ns = "REMOVED", 0.0, 5  # in view and missing: not removed again
    assert update_unobserved(mem, set(), [view(5.0)] * 10, DecayRules(), 2) == []
    assert obj.state == "REMOVED" and obj.removed_ns == 5


def test_untracked_same_class_mask_over_the_projection_counts_as_seen():
    mem, obj = memory_with("chair")
    labels = np.ones((60, 80), np.int32)  # one mask over the whole image
    update_unobserved(mem, set(), [view(5.0, labels=labels, classes=["chair"], t=7)] * 10, DecayRules(), 100)
    assert obj.state == "RECENT" and obj.confidence == 1.0 and obj.last_seen_ns == 7
    mem, obj = memory_with("chair")  # a mask of another class does not
    update_unobserved(mem, set(), [view(5.0, labels=labels, classes=["person"])] * 3, DecayRules(), 100)
    assert obj.confidence == pytest.approx(0.7)


def test_tiny_projection_and_tau_thresholds_skip_decay():
    mem, obj = memory_with(centre=(0, 0, 30.0))  # 0.4 m cube at 30 m: ~1 pixel
    update_unobserved(mem, set(), [view(50.0)] * 10, DecayRules(min_missable_pixels=60), 1)
    assert obj.confidence == 1.0
    update_unobserved(mem, set(), [view(50.0)] * 2, DecayRules(min_missable_pixels=0), 2)
    assert obj.confidence == pytest.approx(0.8)
    mem, obj = memory_with()
    update_unobserved(mem, set(), [view(5.0)] * 3, DecayRules(tau_area=0.9), 1)  # covers < 90 % of the image
    assert obj.confidence == 1.0


def test_moved_pairs_a_removed_object_with_a_same_class_newcomer():
    mem, old = memory_with("backpack", (0, 0, 3.0))
    old.last_seen_ns = 10
    update_unobserved(mem, set(), [view(5.0)] * 10, DecayRules(), 50)
    assert old.state == "REMOVED"
    other_class = mem.create("person", cube((1.5, 0, 3.0)), np.array([[1.5, 0, 3.0]], np.float32), 40, 40, 1)
    new = mem.create("backpack", cube((1.5, 0, 3.0)), np.array([[1.5, 0, 3.0]], np.float32), 40, 40, 1)
    events = pair_moved(mem, DecayRules(), 60)
    assert [(e.kind, e.object_id) for e in events] == [("moved", old.object_id)]
    assert events[0].from_position == pytest.approx(tuple(old.position)) and events[0].position[0] == 1.5
    assert old.moved_to == new.object_id and other_class.moved_from is None
    assert pair_moved(mem, DecayRules(), 70) == []  # reported once


def test_moved_pairs_across_a_confusable_class_only():
    """A backpack the segmenter calls "handbag" at its new place is still the backpack that moved."""
    for families, paired in ((None, True), ((), False)):
        rules = DecayRules() if families is None else DecayRules(families=families)
        mem, old = memory_with("backpack", (0, 0, 3.0))
        old.last_seen_ns = 10
        update_unobserved(mem, set(), [view(5.0)] * 10, rules, 50)
        new = mem.create("handbag", cube((1.5, 0, 3.0)), np.array([[1.5, 0, 3.0]], np.float32), 40, 40, 1)
        assert [e.kind for e in pair_moved(mem, rules, 60)] == (["moved"] if paired else [])
        assert (old.moved_to == new.object_id) is paired


def test_point_sets_are_capped_deterministically():
    rng_a, rng_b = seeded_rng(3, 1, 2), seeded_rng(3, 1, 2)
    a = capped_union(cube((0, 0, 0), n=20), cube((1, 0, 0), n=20), 1000, rng_a)
    b = capped_union(cube((0, 0, 0), n=20), cube((1, 0, 0), n=20), 1000, rng_b)
    assert len(a) == 1000 and np.array_equal(a, b)
    mem = ObjectMemory(seed=0, max_points=500, max_medians=4, max_objects=2)
    o = mem.create("chair", cube((0, 0, 0)), np.zeros((3, 3), np.float32), 0, 0, 0)
    for k in range(5):
        mem.add_observation(o, cube((0, 0, 0.1 * k)), np.zeros((3, 3), np.float32), k, k)
    assert len(o.points) == 500 and len(o.medians) == 4


def test_object_cap_forgets_removed_first_and_merge_aliases():
    mem = ObjectMemory(seed=0, max_points=100, max_medians=4, max_objects=2)
    a = mem.create("chair", cube((0, 0, 0), n=3), np.zeros((1, 3), np.float32), 0, 0, 0)
    b = mem.create("chair", cube((1, 0, 0), n=3), np.zeros((1, 3), np.float32), 0, 0, 0)
    a.state, a.removed_ns = "REMOVED", 5
    c = mem.create("chair", cube((2, 0, 0), n=3), np.zeros((1, 3), np.float32), 0, 0, 0)
    assert set(mem.objects) == {b.object_id, c.object_id}
    mem.merge(b.object_id, c.object_id, 1)
    assert mem.resolve(c.object_id) == b.object_id and len(mem.objects) == 1
