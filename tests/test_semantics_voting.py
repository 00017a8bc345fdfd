"""Mutual voting of masks onto tracklets (paper, 3D segmentation), on hand-built cases with known answers."""

from __future__ import annotations

import numpy as np

from scenevggt.block_types import TrackResult
from scenevggt.semantics.masks import InstanceMask, erode_masks, label_image
from scenevggt.semantics.query_points import grid_query_points
from scenevggt.semantics.tracking import TrackingParams, track_list
from scenevggt.semantics.voting import count_votes, mutual_assignment

H, W = 60, 80


def rect(y0, y1, x0, x1, cls, h=H, w=W) -> InstanceMask:
    m = np.zeros((h, w), bool)
    m[y0:y1, x0:x1] = True
    return InstanceMask(m, cls)


def shifting_tracker(shifts: list[tuple[float, float]], conf: list[float] | None = None):
    """Frame s moves every query point by shifts[s]; confidence per frame (default 1)."""

    def track(q):
        S = len(shifts)
        pts = np.stack([q + np.array(sh, np.float32) for sh in shifts])
        c = np.ones((S, len(q)), np.float32) if conf is None else np.repeat(np.array(conf, np.float32)[:, None],
                                                                           len(q), 1)
        return TrackResult(pts, c, c)

    return track


def test_mutual_assignment_two_masks_compete_for_one_tracklet():
    votes = np.array([[10, 0], [4, 0]])  # both masks prefer tracklet 0; mask 0 has more of its points
    out = mutual_assignment(votes, ["chair", "chair"], ["chair", "chair"])
    assert out.tolist() == [0, -1]


def test_mutual_assignment_is_conservative_second_choice_not_taken():
    # mask 0 votes: t0 5, t1 3; mask 1 votes: t0 6 -> t0 goes to mask 1; mask 0 does NOT fall back to t1
    votes = np.array([[5, 3], [6, 0]])
    out = mutual_assignment(votes, ["chair", "chair"], ["chair", "chair"])
    assert out.tolist() == [-1, 0]


def test_mutual_assignment_refuses_class_mismatch():
    votes = np.array([[20, 2]])  # most support from a backpack tracklet, a little from a chair tracklet
    out = mutual_assignment(votes, ["chair"], ["backpack", "chair"])
    assert out.tolist() == [1]
    assert mutual_assignment(np.array([[20]]), ["chair"], ["backpack"]).tolist() == [-1]


def test_min_votes_and_empty_inputs():
    assert mutual_assignment(np.array([[1]]), ["a"], ["a"], min_votes=2).tolist() == [-1]
    assert mutual_assignment(np.zeros((0, 3), int), [], ["a", "b", "c"]).tolist() == []
    assert mutual_assignment(np.zeros((2, 0), int), ["a", "b"], []).tolist() == [-1, -1]


def test_count_votes_ignores_background():
    votes = count_votes(np.array([0, 0, -1, 1, 1, 1]), np.array([0, 1, 1, 1, 1, 0]), 2, 2)
    assert votes.tolist() == [[1, 1], [1, 2]]


def test_label_image_smaller_mask_wins_overlap():
    big, small = rect(0, 40, 0, 40, "chair"), rect(10, 20, 10, 20, "backpack")
    labels = label_image([big, small], (H, W))
    assert labels[15, 15] == 2 and labels[5, 5] == 1 and labels[50, 70] == 0


def test_grid_points_lie_inside_their_masks_and_small_masks_get_points():
    masks = [rect(0, 40, 0, 40, "chair"), rect(50, 54, 60, 64, "handbag")]  # the handbag: 16 px, no grid point
    pts, owner = grid_query_points(masks, step=8, min_points=4, max_points=1000)
    assert set(owner.tolist()) == {0, 1}
    for (x, y), o in zip(pts.astype(int), owner):
        assert masks[o].mask[y, x]
    assert (owner == 1).sum() >= 4
    pts2, owner2 = grid_query_points(masks, step=8, min_points=4, max_points=10)
    assert len(pts2) <= 10 and set(owner2.tolist()) == {0, 1}


def test_track_list_follows_shift_and_records_empty_states():
    chair0 = rect(10, 30, 10, 30, "chair")
    frames = [[chair0], [rect(10, 30, 20, 40, "chair")], [], [rect(10, 30, 30, 50, "chair")]]
    tr = track_list(frames, (H, W), shifting_tracker([(0, 0), (10, 0), (20, 0), (20, 0)]), TrackingParams(grid_step_px=4))
    assert len(tr.tracklets) == 1
    assert tr.tracklets[0].masks == [0, 0, None, 0]  # frame 2 has no mask: an empty state, not a break
    assert [a.tolist() for a in tr.assignment] == [[0], [0], [], [0]]


def test_track_list_occlusion_points_on_occluder_do_not_vote_across_classes():
    chair = rect(10, 40, 10, 40, "chair")
    person = rect(0, 60, 15, 35, "person")  # walks in front of the chair in frame 1
    frames = [[chair], [chair, person]]
    tr = track_list(frames, (H, W), shifting_tracker([(0, 0), (0, 0)]), TrackingParams(grid_step_px=4))
    # most chair points now land on the person mask (painted on top): refused by class; the chair keeps its id
    assert tr.assignment[1].tolist() == [0, -1]


def test_track_list_new_mask_in_a_middle_frame_is_untracked_not_a_new_tracklet():
    chair = rect(10, 30, 10, 30, "chair")
    frames = [[chair], [chair, rect(40, 55, 50, 70, "backpack")]]
    tr = track_list(frames, (H, W), shifting_tracker([(0, 0), (0, 0)]), TrackingParams(grid_step_px=4))
    assert len(tr.tracklets) == 1
    assert tr.assignment[1].tolist() == [0, -1]


def test_track_list_low_confidence_points_do_not_vote():
    chair = rect(10, 30, 10, 30, "chair")
    tr = track_list([[chair], [chair]], (H, W), shifting_tracker([(0, 0), (0, 0)], conf=[1.0, 0.05]),
                    TrackingParams(grid_step_px=4, track_conf_threshold=0.1))
    assert tr.assignment[1].tolist() == [-1] and tr.tracklets[0].masks == [0, None]


def test_erosion_keeps_small_masks_and_drops_noise():
    big, small, tiny = rect(5, 25, 5, 25, "chair"), rect(30, 36, 30, 36, "handbag"), rect(50, 52, 50, 52, "cup")
    out = erode_masks([big, small, tiny], iterations=1, min_pixels=30)
    assert [m.class_name for m in out] == ["chair", "handbag"]
    assert out[0].area == 18 * 18  # eroded by one pixel each side
    assert out[1].area == 36  # eroding would leave 16 < 30: kept whole


def test_mutual_assignment_lets_a_confusable_class_join():
    """A mask labelled "couch" joins the chair tracklet its points land on when chair/couch form a family."""
    from scenevggt.memory.class_families import CONFUSABLE

    votes = np.array([[12, 0]])
    assert mutual_assignment(votes, ["couch"], ["chair", "backpack"], families=CONFUSABLE).tolist() == [0]
    assert mutual_assignment(votes, ["couch"], ["chair", "backpack"]).tolist() == [-1]  # exact classes only
    assert mutual_assignment(np.array([[0, 12]]), ["handbag"], ["chair", "backpack"], families=CONFUSABLE).tolist() == [1]
