"""A real segmenter's faults (issue 12, `synth --masks noisy`), each rebuilt on a tiny ray-cast scene
(tests/box_scene.py) with exact poses, so what fails is the semantic stage: class confusion between
similar classes and missed detections."""

from __future__ import annotations

import numpy as np

from box_scene import run_semantic_blocks, chair, frame, intrinsics, look_at

N = 10  # frames per block (the pipeline's default block size)
K = intrinsics(320, 240)
FRONT = look_at((0, 0, 0), (0, 0.75, 3.2))
CHAIRS = [chair(1, -0.6, 3.0), chair(2, 0.6, 3.0)]


def run(blocks) -> list:
    return run_semantic_blocks(blocks, N)


def relabelled(things, T, label_of):
    """Frames whose segmenter calls instance 1 `label_of(j)` (None: its class) in block frame j."""
    def make(i, j):
        f = frame(i, things, T, K)
        name = label_of(j)
        if name is not None:
            f.instance_classes = {**f.instance_classes, 1: name}
        return f
    return make


def test_a_chair_called_couch_for_a_few_frames_stays_one_chair():
    """The segmenter calls chair 1 a "couch" in the last frame of block 0 (the next list's keyframe) and in
    the first three of block 1: a tracklet founded on "couch" must still be chair 1, not a new couch at its
    place (an ID switch that is later removed as a phantom)."""
    normal = relabelled(CHAIRS, FRONT, lambda j: None)
    r = run([normal, relabelled(CHAIRS, FRONT, lambda j: "couch" if j == N - 1 else None),
             relabelled(CHAIRS, FRONT, lambda j: "couch" if j < 3 else None), normal, normal])
    ids = sorted({o.object_id for res in r for o in res.objects})
    assert len(ids) == 2, [(o.object_id, o.class_name, o.state) for o in r[-1].objects]
    assert {o.class_name for o in r[-1].objects} == {"chair"}  # the majority of its views say chair
    assert all(o.state == "RECENT" for o in r[-1].objects)
    assert not [e for res in r for e in res.events if e.kind in ("removed", "appeared") and e.class_name == "couch"]
    assert {s.status for s in r[-1].seats} == {"free"} and len(r[-1].seats) == 2


def test_a_confused_label_over_a_remembered_chair_counts_as_seeing_it():
    """With the tracks lost (the keyframe missed every mask), a remembered chair is covered only by masks the
    segmenter calls "couch": that is a sighting of the chair, not a miss that decays it."""
    def lost_then_couch(i, j):
        f = frame(i, CHAIRS, FRONT, K)
        f.instance_classes = {**f.instance_classes, 1: "couch"}
        return f

    def keyframe_missed(i, j):
        f = frame(i, CHAIRS, FRONT, K)
        if j == N - 1:
            f.instance_ids = np.zeros_like(f.instance_ids)
        return f

    r = run([relabelled(CHAIRS, FRONT, lambda j: None), keyframe_missed, lost_then_couch, lost_then_couch])
    chair1 = min(o.object_id for o in r[0].objects)
    state = next(o for o in r[-1].objects if o.object_id == chair1)
    assert state.state == "RECENT" and state.confidence == 1.0 and state.class_name == "chair"
    assert not [e for res in r for e in res.events if e.kind in ("removed", "left_view")]

