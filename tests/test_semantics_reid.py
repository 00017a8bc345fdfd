"""Re-identification: box IoU / containment and the Chamfer distance of per-frame median points."""

from __future__ import annotations

import numpy as np
import pytest

from scenevggt.semantics.reid import (ReidCandidate, ReidParams, ReidTarget, assign_reid, box_containment, box_iou,
                                      chamfer_distance, match_score)


def test_box_iou_known_values():
    a0, a1 = np.zeros(3), np.ones(3)
    assert box_iou(a0, a1, a0, a1) == pytest.approx(1.0)
    assert box_iou(a0, a1, np.array([0.5, 0, 0]), np.array([1.5, 1, 1])) == pytest.approx(0.5 / 1.5)
    assert box_iou(a0, a1, a0 + 2, a1 + 2) == 0.0
    assert box_containment(a0, a1, np.full(3, 0.25), np.full(3, 0.5)) == pytest.approx(1.0)
    assert box_iou(a0, a1, np.full(3, 0.25), np.full(3, 0.5)) == pytest.approx(0.25 ** 3)


def test_chamfer_modes():
    a = np.array([[0, 0, 0], [1, 0, 0]], float)
    b = np.array([[0, 0, 0]], float)
    # a->b: mean(0, 1) = 0.5; b->a: 0
    assert chamfer_distance(a, b, "mean") == pytest.approx(0.25)
    assert chamfer_distance(a, b, "min") == pytest.approx(0.0)
    assert chamfer_distance(a, np.zeros((0, 3)), "mean") == float("inf")


def _cand(cls, centre, half=0.2, n=5, jitter=0.01):
    rng = np.random.default_rng(0)
    c = np.asarray(centre, float)
    med = c + rng.normal(0, jitter, (n, 3))
    return ReidCandidate(cls, med, c - half, c + half)


def _target(oid, cls, centre, half=0.2):
    c = np.asarray(centre, float)
    return ReidTarget(oid, cls, np.repeat(c[None], 8, 0), c - half, c + half)


def test_reentering_object_merges_and_different_class_or_far_one_is_refused():
    params = ReidParams()
    back = _cand("chair", [2.0, 0.1, 0.45])
    assert match_score(back, _target(1, "chair", [2.0, 0.0, 0.45]), params)[0]
    assert not match_score(back, _target(2, "backpack", [2.0, 0.0, 0.45]), params)[0]  # class must agree
    # ... up to the confusions a segmenter makes: a "couch" there is the chair, unless families are off
    assert match_score(back, _target(2, "couch", [2.0, 0.0, 0.45]), params)[0]
    assert not match_score(back, _target(2, "couch", [2.0, 0.0, 0.45]), ReidParams(families=()))[0]
    assert not match_score(back, _target(3, "chair", [3.0, 0.0, 0.45]), params)[0]  # 1 m away: a different chair


def test_iou_alone_can_match_when_medians_disagree():
    c = ReidCandidate("chair", np.array([[0.0, 0, 0]]), np.array([-0.5, -0.5, 0]), np.array([0.5, 0.5, 1]))
    t = ReidTarget(1, "chair", np.array([[0.45, 0, 0]]), np.array([-0.45, -0.5, 0]), np.array([0.55, 0.5, 1]))
    assert match_score(c, t, ReidParams())[0]  # Chamfer 0.45 > 0.3, but IoU ~0.82
    assert not match_score(c, t, ReidParams(use_iou=False))[0]  # the authors' code: Chamfer only


def test_containment_links_a_fragment_to_the_whole_but_can_be_switched_off():
    whole = ReidCandidate("chair", np.array([[2.2, 0.75, 0.5]]), np.array([1.77, 0.52, 0.0]), np.array([2.23, 0.98, 0.95]))
    leg = ReidTarget(1, "chair", np.array([[1.79, 0.55, 0.2]]), np.array([1.77, 0.53, 0.0]), np.array([1.81, 0.57, 0.42]))
    assert match_score(whole, leg, ReidParams())[0]
    assert not match_score(whole, leg, ReidParams(containment_threshold=None))[0]  # paper: IoU only


def test_assignment_is_one_to_one_and_best_first():
    cands = [_cand("chair", [0, 0, 0]), _cand("chair", [0.15, 0, 0])]
    targets = [_target(7, "chair", [0.14, 0, 0]), _target(9, "chair", [0.0, 0, 0])]
    assert assign_reid(cands, targets, ReidParams(use_iou=False)) == [9, 7]
    assert assign_reid(cands[:1] * 2, targets[1:], ReidParams(use_iou=False)).count(9) == 1
