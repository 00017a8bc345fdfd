"""End-to-end semantic targets on the synthetic scene: FrameSource -> build_pipeline (rgbd backend, recorded
segmenter) -> scored against the scene's ground truth. 300 frames at 320x240 (the whole story)."""

from __future__ import annotations

import numpy as np
import pytest

from converters.synthetic.config import SynthConfig
from converters.synthetic.write_mcap import generate_synthetic_mcap
from data_schemas.records import SeatAnswer
from scenevggt.config import PipelineConfig
from scenevggt.pipeline.factory import build_pipeline
from scenevggt.semantics.config import SemanticsConfig
from scenevggt.eval.semantic_scoring import score_pipeline_on_recording, seat_block_counts


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("semantics_e2e") / "scene.mcap"
    generate_synthetic_mcap(path, SynthConfig(frames=300, width=320, height=240))
    config = PipelineConfig(semantics=SemanticsConfig(segmenter="recorded"))
    config.geometry.backend = "rgbd"
    return score_pipeline_on_recording(path, build_pipeline(config))


def test_no_id_switches_for_static_objects(synthetic_run):
    score, _ = synthetic_run
    assert score.id_switches == {}  # chairs, table, laptop, handbag, the person who stays: one id each
    assert score.merges == {}  # and no id covers two objects


def test_moved_bag_and_person_who_left(synthetic_run):
    score, _ = synthetic_run
    kinds = {c.kind: c for c in score.changes}
    assert set(kinds) == {"removed", "moved"}
    for c in score.changes:
        assert len(c.old_output_ids) == 1
        assert c.back_in_view_block is not None and c.removed_block is not None
        assert 0 <= c.removal_delay_blocks <= 1  # REMOVED within 2 blocks of the old place coming back into view
    moved = kinds["moved"]
    assert moved.new_output_ids and moved.new_alive_at_end  # the bag at its new chair is an object, alive
    assert not moved.new_output_ids & moved.old_output_ids  # the bag at its new place is a new instance


def test_free_seat_answers_and_costs(synthetic_run):
    score, diags = synthetic_run
    assert score.seat_blocks >= 10
    assert score.seat_agreement >= 0.95, score.seat_blocks_failed  # measured 18/18
    assert score.seat_free_called >= 20 and score.seat_free_precision == 1.0  # safety: measured 43/43
    assert score.seat_free_gt >= 20 and score.seat_free_recall >= 0.9  # usefulness: measured 33/33
    points = max(d["semantics.memory_points"] for d in diags)
    cap = SemanticsConfig().max_points_per_object * max(d["semantics.objects"] for d in diags)
    assert points <= cap  # object point sets are capped
    # Its share of the block time (target < 30 %) is timing: benchmarks/semantics_synthetic.py measures it. Here
    # only that every block reports its stage time.
    assert all(np.isfinite(d["semantics.total_s"]) and d["semantics.stage_s"] >= 0 for d in diags)


def test_a_phantom_or_occupied_free_seat_fails_the_block():
    def seat(sid, status):
        return SeatAnswer(sid, "chair", status, (0.0, 0.0, 0.0))

    gt = [seat(1, "free"), seat(2, "occupied"), seat(3, "free")]
    link = {10: 1, 20: 2, 30: 3}  # output id -> GT chair; 40 is linked to none (a phantom)
    right = [seat(10, "free"), seat(20, "occupied"), seat(30, "free")]
    c = seat_block_counts(right, gt, {1, 2}, link)  # chair 3 is remembered, out of view
    assert (c.agrees, c.free_called, c.free_called_right, c.free_gt, c.free_found) == (True, 2, 2, 1, 1)
    c = seat_block_counts(right + [seat(40, "free")], gt, {1, 2}, link)
    assert (c.agrees, c.free_called, c.free_called_right) == (False, 3, 2)  # sends someone to no chair
    assert seat_block_counts(right + [seat(40, "occupied")], gt, {1, 2}, link).agrees  # sends no one: no error
    c = seat_block_counts([seat(10, "unknown"), seat(20, "free")], gt, {1, 2}, link)
    assert (c.agrees, c.free_called_right, c.free_found) == (False, 0, 0)  # occupied called free, free one missed
