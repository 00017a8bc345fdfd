"""Issue 12's failures, each rebuilt from a scene whose geometry carries the fault (tests/box_scene.py):
pose error in the reported poses, background depth under mask edges, low resolution."""

from __future__ import annotations

import numpy as np
import pytest

from box_scene import run_semantic_blocks, FLOOR_Y, block_thing, chair, frame, intrinsics, look_at, perturb
from scenevggt.semantics.lifting import lift_mask

N = 10  # frames per block (the pipeline's default block size)
AWAY = look_at((0, 0, 0), (0, 0, -3))  # facing the other way: nothing of the scene in view
SIZES = [(160, 120), (320, 240), (640, 480)]


def run(blocks) -> list:
    return run_semantic_blocks(blocks, N)


def id_at(result, K, T, point) -> int:
    """The output id under a world point in the block's last frame."""
    c = np.linalg.inv(T) @ np.append(point, 1.0)
    u, v = int(round(K.fx * c[0] / c[2] + K.cx)), int(round(K.fy * c[1] / c[2] + K.cy))
    return int(result.instance_ids[-1][v, u])


def obj(result, object_id):
    return next(o for o in result.objects if o.object_id == object_id)


@pytest.mark.parametrize("size", SIZES)
def test_a_mask_edge_never_widens_a_chair(size):
    """Masks dilated by ~1.3 % of the width (more than the stage erodes) take the wall 3 m behind the chair; the lifted box stays chair-sized."""
    K = intrinsics(*size)
    T = look_at((0, 0, 0), (0, 0.75, 3.0))
    seat = chair(1, 0.0, 3.0)
    f = frame(0, [seat], T, K, bleed_px=size[0] // 80)
    mask = f.instance_ids == 1
    pts = lift_mask(mask, f.depth, None, K, T, 0.0, 100_000, edge_jump_rel=0.0, layer_mad_k=0.0)
    lo, hi = np.quantile(pts, [0.02, 0.98], axis=0)
    assert (hi - lo).max() > 1.0  # the fault is there: the raw points span the wall
    kept = lift_mask(mask, f.depth, None, K, T, 0.0, 100_000)
    assert np.quantile(kept[:, 2], 0.98) < 3.6 and len(kept) > 0.5 * (mask & (f.depth < 3.3)).sum()  # the chair
    result = run([lambda i, j: frame(i, [seat], T, K, bleed_px=size[0] // 80)] * 2)[-1]
    (chair_state,) = [o for o in result.objects if o.class_name == "chair"]
    extent = np.subtract(chair_state.box_max, chair_state.box_min)
    assert extent[0] < 0.7 and extent[2] < 0.75 and extent[1] < 1.1, extent  # 0.45 x 0.95 x 0.45 m, never 2 m
    assert chair_state.position[2] == pytest.approx(3.1, abs=0.15)  # mostly its back (z 3.19) is seen


def test_moved_bag_with_a_bleeding_mask_is_a_new_object_and_the_old_seat_frees():
    """The bag moves from chair A to chair B while the camera looks away; it is next seen from the right,
    A's seat hidden. Its mask bleeds onto the wall behind, so its raw points reach back past A (towards
    the old bag's stored place). It must become a new object at once (not wait, untracked, as "maybe the
    old bag"); once A is seen empty, the old bag is removed and paired as moved, and chair A is free."""
    K = intrinsics(320, 240)
    A, B = chair(1, -0.6, 3.5), chair(2, 0.6, 3.5)
    y_bag = FLOOR_Y - 0.45 - 0.15
    bag_at = lambda x: block_thing("backpack", 5, (x, y_bag, 3.45), (0.3, 0.3, 0.2))  # noqa: E731
    front = look_at((0.0, 0.0, 0.0), (0.0, 0.7, 3.5))  # both chairs
    right = look_at((2.5, -0.2, 1.5), (1.2, 0.7, 4.4))  # B whole, A at the left edge, its seat behind B
    before, after = [A, B, bag_at(-0.6)], [A, B, bag_at(0.6)]
    mk = lambda things, T: (lambda i, j: frame(i, things, T, K, bleed_px=2))  # noqa: E731
    r = run([mk(before, front), mk(before, front), mk(before, AWAY), mk(after, right), mk(after, right),
             mk(after, front), mk(after, front), mk(after, front)])
    old_bag = id_at(r[1], K, front, (-0.6, y_bag, 3.36))
    chair_a = id_at(r[1], K, front, (-0.6, 0.35, 3.685))  # its back, above the bag
    new_bag = id_at(r[4], K, right, (0.6, y_bag, 3.36))
    assert old_bag and chair_a and obj(r[1], chair_a).class_name == "chair"
    assert new_bag and new_bag != old_bag  # a new instance at another seat is a new object, in its 1st list
    events = [e for res in r for e in res.events]
    assert any(e.kind == "moved" and e.object_id == old_bag for e in events)  # ... and the old one moved
    assert obj(r[-1], old_bag).state == "REMOVED" and obj(r[-1], new_bag).state == "RECENT"
    seats = {s.seat_id: s.status for s in r[-1].seats}
    assert seats.get(chair_a) == "free", seats  # no stale bag on chair A
    new_box = np.subtract(obj(r[4], new_bag).box_max, obj(r[4], new_bag).box_min)
    assert new_box.max() < 0.6, new_box  # a 0.3 m bag, not a box reaching the wall


def _flicker(things, T_true, K, T_reported):
    """Block frames under a pose error, whose last frame's segmenter missed everything (so the next list
    starts without tracklets and every object must be found again)."""
    def make(i, j):
        f = frame(i, things, T_true, K, T_reported=T_reported)
        if j == N - 1:
            f.instance_ids = np.zeros_like(f.instance_ids)
        return f
    return make


@pytest.mark.parametrize("size", [(320, 240)])
def test_pose_error_and_a_lost_track_do_not_remove_seen_static_objects(size):
    """A few centimetres and degrees of pose error while the tracks are lost: only a fraction of the
    chairs' and table's projected points fall on their masks. One such block must not remove them, and
    when they are tracked again they keep their ids."""
    K = intrinsics(*size)
    T = look_at((0, 0, 0), (0, 0.75, 3.2))
    things = [chair(1, -0.6, 3.0), chair(2, 0.6, 3.0), block_thing("dining table", 3, (0, FLOOR_Y - 0.37, 3.6),
                                                                   (1.0, 0.06, 0.5))]
    T_err = perturb(T, (0.04, 0.0, -0.03), yaw_deg=3.0)
    ok = lambda i, j: frame(i, things, T, K)  # noqa: E731
    r = run([ok, _flicker(things, T, K, T), _flicker(things, T, K, T_err), ok, ok])
    ids = {t.instance_id: id_at(r[0], K, T, p) for t, p in zip(things, [(-0.6, 0.74, 2.95), (0.6, 0.74, 2.95),
                                                                       (0.0, FLOOR_Y - 0.37, 3.36)])}
    assert all(ids.values()), ids
    events = [e for res in r for e in res.events]
    assert not [e for e in events if e.kind == "removed"], [(e.object_id, e.kind) for e in events]
    for oid in ids.values():
        assert obj(r[-1], oid).state == "RECENT"
    assert {id_at(r[-1], K, T, p) for p in [(-0.6, 0.74, 2.95), (0.6, 0.74, 2.95)]} == {ids[1], ids[2]}


@pytest.mark.parametrize("size", SIZES)
def test_a_small_object_that_left_is_removed_at_every_resolution(size):
    """A handbag far away covers ~0.06 % of the image (about 45 px at 320x240, under the old fixed 60 px).
    It leaves while the camera looks away; its place, in plain view again, is evidence of absence."""
    K = intrinsics(*size)
    T = look_at((0, 0, 0), (0, 0.6, 5.0))
    bag = block_thing("handbag", 7, (0.0, 0.6, 5.0), (0.125, 0.125, 0.1))
    here = lambda i, j: frame(i, [bag], T, K)  # noqa: E731
    gone = lambda i, j: frame(i, [], T, K)  # noqa: E731
    away = lambda i, j: frame(i, [], AWAY, K)  # noqa: E731
    r = run([here, here, away, gone, gone])
    (bid,) = {o.object_id for o in r[1].objects}
    area = int((frame(0, [bag], T, K).instance_ids == 7).sum())
    assert 0.0004 < area / (size[0] * size[1]) < 0.0009  # the scene is as small as described
    assert obj(r[1], bid).state == "RECENT"
    kinds = [(b, e.kind) for b, res in enumerate(r) for e in res.events if e.object_id == bid]
    assert (4, "removed") in kinds or (3, "removed") in kinds, kinds  # within 2 blocks of its place in view
    assert obj(r[-1], bid).state == "REMOVED"


def test_a_small_object_still_there_at_low_resolution_is_kept():
    """The other side of the same rule: the handbag that stays is never removed at 160x120."""
    K = intrinsics(160, 120)
    T = look_at((0, 0, 0), (0, 0.6, 5.0))
    bag = block_thing("handbag", 7, (0.0, 0.6, 5.0), (0.125, 0.125, 0.1))
    here = lambda i, j: frame(i, [bag], T, K)  # noqa: E731
    r = run([here, here, _flicker([bag], T, K, T), here])
    assert not [e for res in r for e in res.events if e.kind == "removed"]
