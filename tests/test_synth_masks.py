"""`--masks noisy`: the emulated instance segmenter's faults, measured against the exact masks."""

from __future__ import annotations

import numpy as np
import pytest

from converters.synthetic import SynthConfig, SyntheticScene, generate_synthetic_mcap
from converters.synthetic import mask_noise as MN
from data_schemas import FrameSource, McapFile
from data_schemas import topics as TOP

NOISY = SynthConfig(frames=300, width=320, height=240, masks="noisy")


@pytest.fixture(scope="module")
def observed():
    """(exact ids, true classes, detections, depth) for every third frame of the story."""
    scene = SyntheticScene(NOISY)
    out = []
    for i in range(0, NOISY.frames, 3):
        v = scene.view(i)
        out.append((v.instance_ids, {k: scene.world.objects[k].class_name for k in v.state.placements()},
                    v.detections, v.depth))
    return out


def _pairs(observed, min_pixels=0):
    for exact, classes, det, _ in observed:
        for k in np.flatnonzero(np.bincount(exact.ravel())):
            if k and (exact == k).sum() >= min_pixels:
                yield int(k), exact, classes, det


def test_missed_detections_flicker_in_short_runs(observed):
    chains = MN.MaskNoise(list(range(1, 13)), 20000, 0).missed
    rate = np.mean([c.mean() for c in chains.values()])
    stationary = MN.MISS_START / (MN.MISS_START + 1 - MN.MISS_STAY)
    assert rate == pytest.approx(stationary, rel=0.1)
    edges = np.diff(np.concatenate([[0], chains[1].astype(np.int8), [0]]))
    lengths = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)  # lengths of the missed runs
    assert float(np.mean(lengths)) == pytest.approx(1 / (1 - MN.MISS_STAY), rel=0.15)
    big = [(k, det) for k, exact, _, det in _pairs(observed, min_pixels=400)]
    missed = np.mean([k not in det.classes for k, det in big])
    assert 0.03 < missed < 0.15  # big objects: the chain's ~7 %


def test_boundaries_are_eroded_and_dilated_by_about_a_pixel(observed):
    shifts = []
    for k, exact, _, det in _pairs(observed, min_pixels=300):
        if k not in det.classes:
            continue
        m = exact == k
        perimeter = np.abs(np.diff(m.astype(np.int8), axis=0)).sum() + np.abs(np.diff(m.astype(np.int8), axis=1)).sum()
        shifts.append(((det.instance_ids == k).sum() - m.sum()) / perimeter)  # mean outward shift in pixels
    shifts = np.array(shifts)
    assert (shifts < -0.3).mean() > 0.2 and (shifts > 0.3).mean() > 0.2  # both eroded and dilated masks
    assert np.abs(shifts).max() < 2.5  # about +-1 px at 320 px width (the head's stride is 2 px here)


def test_dilation_never_covers_a_nearer_object(observed):
    taken = 0
    for exact, _, det, depth in observed:
        z = np.nan_to_num(depth, nan=np.inf)
        for k in np.flatnonzero(np.bincount(det.instance_ids.ravel())):
            if not k or k == MN.FALSE_POSITIVE_ID:
                continue
            grown = (det.instance_ids == k) & (exact != k) & (exact != 0)
            for other in np.unique(exact[grown]):
                taken += 1
                assert np.median(z[exact == other]) > np.median(z[exact == k]), (k, other)
    assert taken > 10  # dilated masks do cover farther objects


def test_class_confusion_only_between_similar_classes(observed):
    seen = {}
    for k, _, classes, det in _pairs(observed):
        if k in det.classes and det.classes[k] != classes[k]:
            seen.setdefault((classes[k], det.classes[k]), 0)
            seen[(classes[k], det.classes[k])] += 1
    assert set(seen) <= {("chair", "couch"), ("backpack", "handbag"), ("handbag", "backpack")}
    assert ("chair", "couch") in seen and (("backpack", "handbag") in seen or ("handbag", "backpack") in seen)
    chains = MN.MaskNoise(list(range(1, 13)), 20000, 0).confused
    stationary = MN.CONFUSE_START / (MN.CONFUSE_START + 1 - MN.CONFUSE_STAY)
    assert np.mean([c.mean() for c in chains.values()]) == pytest.approx(stationary, rel=0.12)


def test_false_positives_on_structure_with_low_scores(observed):
    fps = [(exact, det) for exact, _, det, _ in observed if MN.FALSE_POSITIVE_ID in det.classes]
    assert 1 <= len(fps) <= 3 * MN.FALSE_POSITIVE_RATE * len(observed)
    for exact, det in fps:
        blob = det.instance_ids == MN.FALSE_POSITIVE_ID
        assert blob.sum() > 0 and (exact[blob] == 0).all()
        assert det.classes[MN.FALSE_POSITIVE_ID] in MN.FALSE_POSITIVE_CLASSES
        assert 0.3 <= det.scores[MN.FALSE_POSITIVE_ID] <= 0.55


def test_scores_rank_big_true_detections_above_confused_and_false_ones(observed):
    true_big, confused = [], []
    for k, exact, classes, det in _pairs(observed):
        if k not in det.scores:
            continue
        assert 0.3 <= det.scores[k] <= 0.99
        if det.classes[k] != classes[k]:
            confused.append(det.scores[k])
        elif (exact == k).sum() > 0.02 * exact.size:
            true_big.append(det.scores[k])
    assert np.mean(true_big) > 0.85 and np.mean(confused) < np.mean(true_big) - 0.1


def test_noisy_masks_and_scores_reach_the_recording_and_exact_ones_stay_exact(tmp_path):
    noisy, exact = tmp_path / "noisy.mcap", tmp_path / "exact.mcap"
    generate_synthetic_mcap(noisy, SynthConfig(frames=40, width=96, height=72, masks="noisy"))
    generate_synthetic_mcap(exact, SynthConfig(frames=40, width=96, height=72))
    scene = SyntheticScene(SynthConfig(frames=40, width=96, height=72))
    differ = 0
    for f_noisy, f_exact in zip(FrameSource(noisy), FrameSource(exact)):
        truth = scene.view(f_exact.index).instance_ids
        assert np.array_equal(f_exact.instance_ids, truth)
        differ += not np.array_equal(f_noisy.instance_ids, truth)
        assert set(f_noisy.instance_classes) >= set(int(i) for i in np.unique(f_noisy.instance_ids) if i)
    assert differ > 30
    tables = [m.message for m in McapFile(noisy).messages([TOP.INSTANCE_CLASSES])]
    assert len(tables) == 40 and all(set(t["scores"]) == set(t["classes"]) for t in tables)
    assert all("scores" not in m.message for m in McapFile(exact).messages([TOP.INSTANCE_CLASSES]))
