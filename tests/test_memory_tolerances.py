"""The memory's tolerances for realistic geometry (issue 12): pose error, distance, occlusion, outliers."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from scenevggt.memory.change_detector import DecayRules, FrameView, check_block, update_unobserved
from scenevggt.memory.object_memory import ObjectMemory
from scenevggt.memory.robust_box import robust_box
from scenevggt.memory.visibility import object_visibility
from scenevggt.semantics.reid import ReidCandidate, ReidParams, ReidTarget, match_score

W, H = 320, 240
K = CameraIntrinsics(W, H, 277.0, 277.0, 159.5, 119.5)


def cube(centre, half=0.2, n=12):
    g = np.linspace(-half, half, n)
    return (np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3) + np.asarray(centre, float)).astype(np.float32)


def memory_with(centre=(0.0, 0.0, 3.0), cls="chair"):
    mem = ObjectMemory(seed=0, max_points=4096, max_medians=64, max_objects=16)
    return mem, mem.create(cls, cube(centre), np.array([centre], np.float32), 0, 0, 0)


def box_labels(centre, half, shift_px=0):
    """A label image with one mask (label 1) where a cube at `centre` projects, shifted sideways."""
    z = centre[2] - half
    u0 = int(K.fx * (centre[0] - half) / z + K.cx) + shift_px
    u1 = int(K.fx * (centre[0] + half) / z + K.cx) + shift_px
    v0, v1 = int(K.fy * (centre[1] - half) / z + K.cy), int(K.fy * (centre[1] + half) / z + K.cy)
    labels = np.zeros((H, W), np.int32)
    labels[v0:v1 + 1, max(0, u0):u1 + 1] = 1
    return labels


def view(depth=10.0, labels=None, classes=None, t=0):
    return FrameView(t, np.eye(4), K, np.full((H, W), depth, np.float32), labels, classes)


def test_pixel_radius_follows_pose_uncertainty_and_distance():
    rules = DecayRules(pose_sigma_m=0.03, pose_sigma_deg=1.0)
    assert rules.pixel_radius(277.0, 3.0) == int(np.ceil(277 * (np.tan(np.radians(1.0)) + 0.01)))  # 8 px
    assert rules.pixel_radius(277.0, 1.0) > rules.pixel_radius(277.0, 6.0)  # translation matters more near
    assert DecayRules().pixel_radius(277.0, 3.0) == 0  # no uncertainty, no radius (the paper's test)


def test_a_shifted_mask_still_sees_the_object_under_pose_uncertainty():
    """A pose error moves the projection ~35 px off the chair's mask (0.2 m wide at 3 m: ~40 px)."""
    _, obj = memory_with()
    views = [view(labels=box_labels((0, 0, 3.0), 0.2, shift_px=35), classes=["chair"], t=i) for i in range(5)]
    exact = check_block(obj, views, DecayRules())
    assert exact.misses == 5 and not exact.seen_untracked_ns  # today's fixed test calls it missing
    tolerant = check_block(obj, views, DecayRules(pose_sigma_m=0.05, pose_sigma_deg=4.0))
    assert tolerant.misses == 0 and len(tolerant.seen_untracked_ns) == 5


def test_one_block_of_misses_cannot_remove_a_confident_object():
    mem, obj = memory_with()
    rules = DecayRules(eta=0.1, max_block_decay=0.5)
    events = update_unobserved(mem, set(), [view(t=i) for i in range(10)], rules, 100)
    assert obj.state == "RETAINED" and obj.confidence == pytest.approx(0.5)
    assert [e.kind for e in events] == ["left_view"]
    events = update_unobserved(mem, set(), [view(t=i) for i in range(10, 20)], rules, 200)
    assert obj.state == "REMOVED" and [e.kind for e in events] == ["removed"]  # the second block decides
    mem, obj = memory_with()
    update_unobserved(mem, set(), [view(t=i) for i in range(10)], DecayRules(eta=0.1), 100)
    assert obj.state == "REMOVED"  # without the cap (the paper's rule) one block does it


def test_absence_needs_evidence_over_enough_of_the_expected_area():
    """Most of the cube hidden behind a nearer surface: what shows is too little to call it gone."""
    _, obj = memory_with()
    depth = np.full((H, W), 10.0, np.float32)
    u_split = int(K.fx * 0.1 / 2.8 + K.cx)  # everything left of x = +0.1 m is behind an occluder at 1 m
    depth[:, :u_split] = 1.0
    v = FrameView(0, np.eye(4), K, depth)
    vis = object_visibility(obj.points, np.eye(4), K, depth, 0.001)
    assert 0.1 < vis.f_vis < 0.4
    assert check_block(obj, [v], DecayRules()).misses == 1  # the paper's tau_vis = 0 counts it
    assert check_block(obj, [v], DecayRules(min_absence_share=0.4)).misses == 0


@pytest.mark.parametrize("size", [(160, 120), (320, 240), (640, 480)])
def test_missability_is_a_share_of_the_image(size):
    """The same small cube at the same place: missable at every resolution, or at none."""
    w, h = size
    k = CameraIntrinsics(w, h, 277.0 * w / 320, 277.0 * h / 240, (w - 1) / 2, (h - 1) / 2)
    rules = DecayRules(min_missable_pixels=10, min_missable_fraction=0.0003)
    mem = ObjectMemory(seed=0, max_points=4096, max_medians=64, max_objects=4)
    near = mem.create("handbag", cube((0, 0, 5.0), half=0.06, n=40), np.zeros((1, 3), np.float32), 0, 0, 0)
    far = mem.create("handbag", cube((0.5, 0, 12.0), half=0.06, n=40), np.zeros((1, 3), np.float32), 0, 0, 0)
    v = FrameView(0, np.eye(4), k, np.full((h, w), 30.0, np.float32))
    assert check_block(near, [v], rules).misses == 1  # ~0.07 % of the image
    assert check_block(far, [v], rules).misses == 0  # ~0.01 %: a segmenter would not have found it either


def test_depth_tolerance_grows_with_distance():
    """A far object whose observed depth reads 4 cm short (noise): with a fixed 1 mm it looks occluded."""
    _, obj = memory_with(centre=(0, 0, 8.0))
    surface = np.full((H, W), 7.76, np.float32)  # 4 cm in front of the cube's front face (7.8 m)
    assert object_visibility(obj.points, np.eye(4), K, surface, 0.001).visible == 0
    vis = object_visibility(obj.points, np.eye(4), K, surface, 0.001, 0.01)
    assert vis.f_vis > 0.05 and vis.median_depth == pytest.approx(8.0, abs=0.05)


def test_robust_box_ignores_a_bled_background_minority():
    rng = np.random.default_rng(0)
    chair = rng.uniform([-0.25, 0.0, 2.8], [0.25, 0.9, 3.2], size=(800, 3))
    wall = rng.uniform([-1.0, -0.5, 5.8], [1.0, 1.2, 6.0], size=(200, 3))  # 20 % behind the mask edge
    pts = np.concatenate([chair, wall])
    lo_q, hi_q = np.quantile(pts, [0.02, 0.98], axis=0)
    assert (hi_q - lo_q)[2] > 2.5  # quantiles alone follow the wall
    lo, hi = robust_box(pts, 0.02)
    assert (hi - lo)[2] < 0.5 and (hi - lo)[0] < 0.6 and hi[2] < 3.3


def test_a_missed_object_is_re_identified_by_place_only():
    """The old bag's box overlaps the newcomer's, but the memory saw the old place empty: not the same bag."""
    params = ReidParams()
    old = dict(object_id=1, class_name="backpack", medians=np.array([[0.0, 0.0, 3.0]]),
               box_min=np.array([-0.2, -0.2, 2.8]), box_max=np.array([0.2, 0.2, 3.2]))
    new = ReidCandidate("backpack", np.array([[0.0, 0.0, 3.7]]), np.array([-0.2, -0.2, 2.9]),
                        np.array([0.2, 0.2, 3.9]))
    assert match_score(new, ReidTarget(**old), params)[0]  # box overlap alone would take it
    assert not match_score(new, ReidTarget(**old, missed=True), params)[0]
    same_place = ReidCandidate("backpack", np.array([[0.05, 0.0, 3.05]]), new.box_min, new.box_max)
    assert match_score(same_place, ReidTarget(**old, missed=True), params)[0]  # Chamfer: it is back
