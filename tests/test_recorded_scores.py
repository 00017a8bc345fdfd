"""Recorded segmenter scores: decoded into `Frame`, carried by the recorded masks, weighing the class vote."""

from __future__ import annotations

import numpy as np
import pytest

from converters.synthetic import SynthConfig, generate_synthetic_mcap
from data_schemas import FrameSource, McapFile
from data_schemas import topics as TOP
from data_schemas.errors import ContractError
from data_schemas.json_messages import decode_instance_scores
from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.memory.memory_object import MemoryObject
from scenevggt.semantics.recorded import RecordedSegmenter


def test_noisy_recording_scores_reach_the_frames_and_the_masks(tmp_path):
    path = tmp_path / "noisy.mcap"
    generate_synthetic_mcap(path, SynthConfig(frames=12, width=96, height=72, masks="noisy"))
    recorded = {m.log_time_ns: {int(k): float(v) for k, v in m.message["scores"].items()}
                for m in McapFile(path).messages([TOP.INSTANCE_CLASSES])}
    seg = RecordedSegmenter()
    scores_seen = []
    for frame in FrameSource(path):
        assert frame.instance_scores == recorded[frame.timestamp_ns]
        present = {int(v) for v in np.unique(frame.instance_ids) if v and int(v) in frame.instance_classes}
        masks = seg.segment(frame)
        assert len(masks) == len(present)
        by_score = sorted(m.score for m in masks)
        assert by_score == sorted(frame.instance_scores[v] for v in present)
        scores_seen += by_score
    assert len(scores_seen) > 20 and 0.3 <= min(scores_seen) and max(scores_seen) <= 0.99
    assert np.mean(scores_seen) < 0.97  # not every mask at 1.0 (what main's RecordedSegmenter gave)


def test_recording_without_scores_gives_every_mask_one(tmp_path):
    path = tmp_path / "exact.mcap"
    generate_synthetic_mcap(path, SynthConfig(frames=6, width=96, height=72))
    frames = list(FrameSource(path))
    assert all(f.instance_scores is None for f in frames)
    masks = [m for f in frames for m in RecordedSegmenter().segment(f)]
    assert masks and all(m.score == 1.0 for m in masks)


def test_bad_scores_are_a_contract_error():
    assert decode_instance_scores({"classes": {"1": "chair"}}) is None
    assert decode_instance_scores({"scores": {"1": 0.5}}) == {1: 0.5}
    with pytest.raises(ContractError, match="scores"):
        decode_instance_scores({"scores": {"1": "high"}})


def test_recorded_scores_weigh_the_class_vote():
    """Two weak "couch" masks (a confusion, scored low) against one confident "chair": the object stays a chair.
    With every score at 1.0 the two couches would outvote it."""
    intr = CameraIntrinsics(8, 8, 10.0, 10.0, 3.5, 3.5)
    ids = np.zeros((8, 8), np.uint16)
    ids[2:6, 2:6] = 1
    frames = [Frame(i, i, np.zeros((8, 8, 3), np.uint8), intr, instance_ids=ids, instance_classes={1: c},
                    instance_scores={1: s}) for i, (c, s) in enumerate([("chair", 0.92), ("couch", 0.38),
                                                                         ("couch", 0.41)])]
    obj = MemoryObject(1, "couch", np.zeros((1, 3), np.float32), np.zeros((1, 3), np.float32), 0, 0, 0)
    for f in frames:
        (mask,) = RecordedSegmenter().segment(f)
        obj.vote_class({mask.class_name: mask.score})
    assert obj.class_name == "chair"
    assert obj.class_votes == pytest.approx({"chair": 0.92, "couch": 0.79})
