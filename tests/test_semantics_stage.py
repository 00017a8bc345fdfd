"""The semantic stage on hand-built blocks (oracle geometry): ids across blocks, re-entry, change, outputs."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.config import PipelineConfig
from scenevggt.errors import ConfigError, PipelineError
from scenevggt.memory.change_detector import DecayRules
from scenevggt.semantics.config import SemanticsConfig
from scenevggt.semantics.stage import SemanticResult, SemanticStage
from scenevggt.testing.oracle_geometry import oracle_block

H, W = 60, 80
K = CameraIntrinsics(W, H, 60.0, 60.0, 39.5, 29.5)
AWAY = np.diag([-1.0, 1.0, -1.0, 1.0])  # turned 180 deg about y


def frame(i, objects=(), T=np.eye(4), wall=5.0):
    """objects: (class, instance id, y0, y1, x0, x1, depth) patches on a wall; looking away shows only wall."""
    depth = np.full((H, W), wall, np.float32)
    ids = np.zeros((H, W), np.uint16)
    classes = {}
    if T is not AWAY:
        for cls, iid, y0, y1, x0, x1, z in objects:
            depth[y0:y1, x0:x1] = z
            ids[y0:y1, x0:x1] = iid
            classes[iid] = cls
    return Frame(i, 1_000_000_000 + i * 33_333_333, np.zeros((H, W, 3), np.uint8), K, depth, K, None, None,
                 T.copy(), ids, classes)


CHAIR = ("chair", 3, 20, 40, 10, 30, 3.0)
BAG = ("backpack", 4, 25, 35, 45, 60, 2.5)


def run(stage, blocks, n=5):
    """blocks: list of callables index -> Frame; keyframe = previous list's last frame."""
    results, carried, idx = [], [], 0
    for b, make in enumerate(blocks):
        frames = [make(idx + j) for j in range(n)]
        idx += n
        results.append(stage.process(oracle_block(b, carried + frames, len(carried))))
        carried = frames[-1:]
    return results


def ids_in(result, iid_region=(30, 20)):
    return {int(img[iid_region]) for img in result.instance_ids}


def test_result_shapes_and_ids():
    stage = SemanticStage(SemanticsConfig(segmenter="recorded"), seed=0)
    (r,) = run(stage, [lambda i: frame(i, [CHAIR, BAG])])
    assert isinstance(r, SemanticResult) and len(r.instance_ids) == 5
    img = r.instance_ids[0]
    assert img.dtype == np.uint16 and img.shape == (H, W)
    chair_id, bag_id = int(img[30, 20]), int(img[30, 52])
    assert chair_id > 0 and bag_id > 0 and chair_id != bag_id and img[5, 5] == 0
    assert {o.class_name for o in r.objects} == {"chair", "backpack"}
    chair = next(o for o in r.objects if o.object_id == chair_id)
    assert chair.state == "RECENT" and chair.position[2] == pytest.approx(3.0, abs=0.01)
    assert sorted(e.kind for e in r.events) == ["appeared", "appeared"]
    # the "chair" is a flat patch on the wall: no seat top was seen, so it is not called free (seat_top.py)
    assert [s.seat_id for s in r.seats] == [chair_id] and r.seats[0].status == "unknown"
    assert r.seats[0].distance_m == pytest.approx(np.linalg.norm(chair.position), rel=1e-6)
    for key in ("semantics.segment_s", "semantics.track_backend_s", "semantics.lift_s", "semantics.reid_s",
                "semantics.memory_s", "semantics.total_s"):
        assert r.diagnostics[key] >= 0


def test_object_leaves_view_and_reenters_with_the_same_id():
    stage = SemanticStage(SemanticsConfig(segmenter="recorded"), seed=0)
    here = lambda i: frame(i, [CHAIR])  # noqa: E731
    away = lambda i: frame(i, [CHAIR], T=AWAY)  # noqa: E731
    r = run(stage, [here, away, away, here, here])
    first = ids_in(r[0]) - {0}
    assert len(first) == 1
    (cid,) = first
    assert next(o for o in r[1].objects if o.object_id == cid).state == "RETAINED"
    assert any(e.kind == "left_view" and e.object_id == cid for e in r[1].events)
    assert ids_in(r[4]) == {cid}  # tracked again under its old id
    assert len(r[4].objects) == 1 and r[4].objects[0].state == "RECENT"


def test_object_gone_from_its_place_is_removed_and_a_different_class_there_is_new():
    stage = SemanticStage(SemanticsConfig(segmenter="recorded"), seed=0)
    chair_here = lambda i: frame(i, [CHAIR])  # noqa: E731
    bag_there = lambda i: frame(i, [("backpack", 3, 20, 40, 10, 30, 2.9)])  # same place, another class
    empty = lambda i: frame(i, [])  # noqa: E731
    r = run(stage, [chair_here, empty, empty, bag_there, bag_there])
    (cid,) = ids_in(r[0]) - {0}
    chair = lambda res: next(o for o in res.objects if o.object_id == cid)  # noqa: E731
    assert chair(r[1]).state == "RETAINED" and chair(r[1]).confidence == pytest.approx(0.5)  # 5 misses x 0.1
    assert chair(r[2]).state == "REMOVED" and chair(r[2]).confidence == 0.0
    assert any(e.kind == "removed" and e.object_id == cid for e in r[2].events)
    bag_ids = ids_in(r[4]) - {0}
    assert len(bag_ids) == 1 and cid not in bag_ids  # class consistency: the bag is not the chair
    assert chair(r[4]).state == "REMOVED"


def test_occluded_object_is_not_removed():
    stage = SemanticStage(SemanticsConfig(segmenter="recorded"), seed=0)
    person = ("person", 9, 0, 60, 5, 35, 1.5)  # stands in front of the chair, covering it
    r = run(stage, [lambda i: frame(i, [CHAIR]), lambda i: frame(i, [person]), lambda i: frame(i, [person])])
    (cid,) = ids_in(r[0]) - {0}
    chair = next(o for o in r[2].objects if o.object_id == cid)
    assert chair.state == "RETAINED" and chair.confidence == 1.0


def test_determinism_and_bounded_memory():
    cfg = SemanticsConfig(segmenter="recorded", max_points_per_object=64)
    outs = []
    for _ in range(2):
        stage = SemanticStage(cfg, seed=5)
        r = run(stage, [lambda i: frame(i, [CHAIR, BAG])] * 3)
        outs.append((r, stage))
    (ra, sa), (rb, sb) = outs
    assert [o.position for o in ra[-1].objects] == [o.position for o in rb[-1].objects]
    assert all(len(o.points) <= 64 for o in sa.memory.objects.values())
    assert ra[-1].diagnostics["semantics.memory_points"] <= 2 * 64


def test_none_segmenter_returns_empty_results_and_bad_config_is_refused():
    stage = SemanticStage(SemanticsConfig(segmenter="none"), seed=0)
    (r,) = run(stage, [lambda i: frame(i, [CHAIR])])
    assert r.instance_ids == [None] * 5 and r.objects == [] and r.seats == []
    with pytest.raises(ConfigError, match="segmenter"):
        SemanticStage(SemanticsConfig(segmenter="sam"), seed=0)
    with pytest.raises(ConfigError, match="decay.decay_unit must be one of 'frame', 'block', got 'hour'"):
        SemanticStage(SemanticsConfig(segmenter="recorded", decay=DecayRules(decay_unit="hour")), seed=0)


def test_recorded_segmenter_needs_the_instance_channel():
    stage = SemanticStage(SemanticsConfig(segmenter="recorded"), seed=0)
    f = frame(0, [CHAIR])
    f.instance_ids = None
    with pytest.raises(PipelineError, match="instance"):
        stage.process(oracle_block(0, [f], 0))


def test_pipeline_config_carries_the_semantics_config():
    assert PipelineConfig().semantics.segmenter == "none"
    assert SemanticsConfig().reid.chamfer_threshold_m == 0.3 and SemanticsConfig().tracking.track_conf_threshold == 0.1
