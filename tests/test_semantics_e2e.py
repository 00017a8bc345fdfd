"""End-to-end semantic targets on the synthetic scene: FrameSource -> build_pipeline (rgbd backend, recorded
segmenter) -> scored against the scene's ground truth. 300 frames at 320x240 (the whole story)."""

from __future__ import annotations

import numpy as np
import pytest

from converters.synthetic.config import SynthConfig
from converters.synthetic.write_mcap import generate_synthetic_mcap
from scenevggt.config import PipelineConfig
from scenevggt.pipeline.factory import build_pipeline
from scenevggt.semantics.config import SemanticsConfig
from scenevggt.eval.semantic_scoring import score_pipeline_on_recording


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
    assert not moved.new_output_ids & moved.old_output_ids or moved.removed_block is None


def test_free_seat_answers_and_costs(synthetic_run):
    score, diags = synthetic_run
    assert score.seat_blocks >= 10
    assert score.seat_agreement >= 0.95, score.seat_blocks_failed
    points = max(d["semantics.memory_points"] for d in diags)
    cap = SemanticsConfig().max_points_per_object * max(d["semantics.objects"] for d in diags)
    assert points <= cap  # object point sets are capped
    share = sum(d["semantics.stage_s"] for d in diags) / sum(d["block.total_s"] for d in diags)
    assert share < 0.5  # target < 30 % (measured ~15 %); loose here: CI timing is noisy
    assert all(np.isfinite(d["semantics.total_s"]) for d in diags)
