"""`scenevggt segment`: copy + instance channel, round trip through FrameSource, errors, valid MCAP."""

from __future__ import annotations

import numpy as np
import pytest

from converters.synthetic.config import SynthConfig
from converters.synthetic.write_mcap import generate_synthetic_mcap
from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.reader import McapFile
from scenevggt.cli import main
from scenevggt.commands import segment as segment_command
from scenevggt.semantics.masks import InstanceMask


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("segment") / "in.mcap"
    generate_synthetic_mcap(path, SynthConfig(frames=6, width=160, height=120))
    return path


class FakeYolo:
    """Stands in for Ultralytics: a chair box and a person box in every frame."""

    name = "yolo"

    def segment(self, frame):
        h, w = frame.rgb.shape[:2]
        a = np.zeros((h, w), bool)
        a[10:50, 10:60] = True
        b = np.zeros((h, w), bool)
        b[30:40, 30:40] = True  # on top of the chair: smaller wins in the label image
        return [InstanceMask(a, "chair", 0.9), InstanceMask(b, "person", 0.8)]


def counts(path):
    return {c.topic: c.message_count for c in McapFile(path).channels()}


def test_segment_writes_instance_channel_and_copies_everything(recording, tmp_path, monkeypatch, assert_valid_mcap,
                                                                capsys):
    monkeypatch.setattr(segment_command, "make_segmenter", lambda config: FakeYolo())
    out = tmp_path / "out.mcap"
    assert main(["segment", str(recording), "-o", str(out), "--segmenter", "yolo"]) == 0
    assert "6 frames segmented" in capsys.readouterr().out
    assert_valid_mcap(out)
    before, after = counts(recording), counts(out)
    for topic, n in before.items():
        if topic not in (T.INSTANCE_IMAGE, T.INSTANCE_CLASSES):
            assert after[topic] == n, topic
    assert after[T.INSTANCE_IMAGE] == 6 and after[T.INSTANCE_CLASSES] == 6
    frames = list(FrameSource(out))
    assert len(frames) == 6
    f = frames[0]
    assert f.instance_ids.dtype == np.uint16 and f.instance_ids.shape == (120, 160)
    assert f.instance_classes == {1: "chair", 2: "person"}
    assert f.instance_ids[35, 35] == 2 and f.instance_ids[15, 15] == 1 and f.instance_ids[100, 150] == 0
    src = list(FrameSource(recording))
    assert np.array_equal(f.rgb, src[0].rgb) and np.allclose(f.depth, src[0].depth, equal_nan=True)
    assert "scenevggt segment --segmenter yolo" in McapFile(out).metadata()[T.RECORDING_METADATA]["notes"]


def test_recorded_segmenter_round_trip_keeps_the_masks(recording, tmp_path, assert_valid_mcap):
    out = tmp_path / "rec.mcap"
    assert main(["segment", str(recording), "-o", str(out), "--segmenter", "recorded"]) == 0
    assert_valid_mcap(out)
    for a, b in zip(FrameSource(recording), FrameSource(out)):
        for gt_id, cls in a.instance_classes.items():
            region = a.instance_ids == gt_id
            if not region.any():
                continue
            new_ids = np.unique(b.instance_ids[region])
            assert len(new_ids) == 1 and b.instance_classes[int(new_ids[0])] == cls


def test_errors_name_the_problem_and_leave_nothing(recording, tmp_path, monkeypatch, capsys):
    assert main(["segment", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "x.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "x.mcap").exists()
    existing = tmp_path / "exists.mcap"
    existing.write_bytes(b"keep me")
    monkeypatch.setattr(segment_command, "make_segmenter", lambda config: FakeYolo())
    assert main(["segment", str(recording), "-o", str(existing)]) == 2
    assert existing.read_bytes() == b"keep me"
    monkeypatch.undo()
    import sys

    monkeypatch.setitem(sys.modules, "ultralytics", None)
    assert main(["segment", str(recording), "-o", str(tmp_path / "y.mcap"), "--segmenter", "yolo"]) == 2
    assert "optional extra" in capsys.readouterr().err
    assert not (tmp_path / "y.mcap").exists()


def test_segmented_recording_carries_the_segmenter_scores(recording, tmp_path, monkeypatch):
    """The masks of a segmented recording vote with the segmenter's confidence, not 1.0 (issue 12): the
    scores are written beside the classes, read back into the frames and into the recorded masks."""
    from scenevggt.semantics.recorded import RecordedSegmenter

    monkeypatch.setattr(segment_command, "make_segmenter", lambda config: FakeYolo())
    out = tmp_path / "scored.mcap"
    assert main(["segment", str(recording), "-o", str(out), "--segmenter", "yolo"]) == 0
    frame = next(iter(FrameSource(out)))
    assert frame.instance_scores == pytest.approx({1: 0.9, 2: 0.8})
    masks = RecordedSegmenter().segment(frame)
    assert sorted((m.class_name, m.score) for m in masks) == [("chair", pytest.approx(0.9)),
                                                              ("person", pytest.approx(0.8))]


def test_resegmenting_a_scored_recording_keeps_each_instance_score(tmp_path):
    """`--segmenter recorded` over noisy synthetic masks (which carry scores) renumbers the instances but
    each keeps its score."""
    noisy = tmp_path / "noisy.mcap"
    generate_synthetic_mcap(noisy, SynthConfig(frames=3, width=160, height=120, masks="noisy"))
    out = tmp_path / "again.mcap"
    assert main(["segment", str(noisy), "-o", str(out), "--segmenter", "recorded"]) == 0
    checked = 0
    for a, b in zip(FrameSource(noisy), FrameSource(out)):
        assert a.instance_scores and b.instance_scores
        for new_id, score in b.instance_scores.items():
            old = np.unique(a.instance_ids[b.instance_ids == new_id])
            if len(old) == 1:  # an instance not partly covered by a smaller one
                assert score == pytest.approx(a.instance_scores[int(old[0])])
                checked += 1
    assert checked >= 3
