"""The one object / event / seat timeline reader (data_schemas/timeline.py) and the one object matcher with its
two link rules (scenevggt/eval/object_matching.py)."""

from __future__ import annotations

import numpy as np

from data_schemas import topics as T
from data_schemas.json_messages import change_events_message, object_states_message, seat_answers_message
from data_schemas.reader import McapFile
from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer
from data_schemas.timeline import GROUND_TRUTH_TOPICS, OUTPUT_TOPICS, ObjectTimeline, read_timeline
from data_schemas.writer import McapWriter
from scenevggt.diff.run_data import load_run
from scenevggt.eval.object_matching import IdLinks, link_by_pixels, link_by_radius

T0 = 1_700_000_000_000_000_000


def _obj(oid, cls, pos, state="RECENT"):
    return ObjectState(oid, cls, state, 1.0, pos, pos, pos, T0, T0)


def _write(path):
    chair, bag = _obj(1, "chair", (1.0, 0.0, 2.0)), _obj(2, "backpack", (0.0, 0.0, 1.0))
    moved = ChangeEvent(T0 + 2, 2, "backpack", "moved", (0.5, 0.0, 1.0), "", (0.0, 0.0, 1.0))
    with McapWriter(path, {"source_format": "test"}) as w:
        for i in range(3):
            t = T0 + i
            w.write(T.OBJECT_STATES, object_states_message(t, [chair, bag][: i + 1]), t)
            w.write(T.SEATS, seat_answers_message(t, [SeatAnswer(1, "chair", "free", (1.0, 0.0, 2.0))]), t)
            w.write(T.GT_OBJECTS, object_states_message(t, [chair]), t)
        w.write(T.CHANGE_EVENTS, change_events_message(T0 + 2, [moved]), T0 + 2)
    return chair, bag, moved


def test_one_reader_for_output_and_ground_truth_channels(tmp_path):
    path = tmp_path / "out.mcap"
    chair, bag, moved = _write(path)
    out = read_timeline(path)
    assert [(t - T0, [o.object_id for o in objs]) for t, objs in out.objects] == [(0, [1]), (1, [1, 2]), (2, [1, 2])]
    assert out.events == [moved] and out.events[0].from_position == (0.0, 0.0, 1.0)
    assert [t - T0 for t, _ in out.seats] == [0, 1, 2] and out.seats[0][1][0].status == "free"
    gt = read_timeline(McapFile(path), GROUND_TRUTH_TOPICS)
    assert gt.objects_by_time() == {T0 + i: [chair] for i in range(3)}
    assert gt.events == [] and gt.seats == []  # channels the file lacks stay empty
    # diff reads the same timeline in its one pass over the file
    run = load_run(path)
    assert (run.objects, run.events, run.seats) == (out.objects, out.events, out.seats)


def test_take_leaves_other_channels_alone(tmp_path):
    path = tmp_path / "out.mcap"
    _write(path)
    timeline = ObjectTimeline()
    taken = [timeline.take(m, OUTPUT_TOPICS) for m in McapFile(path).messages()]
    assert taken.count(True) == 7 and taken.count(False) == 3 and len(timeline.objects) == 3


def test_pixel_rule_needs_a_majority_and_enough_pixels():
    gt = np.zeros((10, 10), np.int32)
    gt[:, :5], gt[:, 5:] = 3, 4
    out = np.zeros_like(gt)
    out[:, 3:5] = 7  # 20 px, all on GT 3
    out[:, 6:] = 8  # 40 px on GT 4
    out[0, :3] = 9  # 3 px: too few
    assert link_by_pixels(out, gt) == {7: 3, 8: 4}
    out[:, 4:6] = 5  # 10 px on 3, 10 on 4: the majority has 10 of 20 >= 0.5, but fewer than 20 px
    assert 5 not in link_by_pixels(out, gt) and link_by_pixels(out, gt, min_pixels=10)[5] in (3, 4)
    assert link_by_pixels(None, gt) == {}


def test_radius_rule_is_one_to_one_by_class_and_nearest_first():
    gt = [_obj(1, "chair", (0.0, 0, 0)), _obj(2, "chair", (1.0, 0, 0)), _obj(3, "cup", (2.0, 0, 0))]
    est = [_obj(10, "chair", (0.6, 0, 0)), _obj(11, "chair", (0.9, 0, 0)), _obj(12, "chair", (2.0, 0, 0))]
    positions = np.array([o.position for o in est])
    # 11 takes chair 2 (0.1 m) first; 10 then gets chair 1 (0.6 m); 12 is a chair, not the cup
    assert sorted(link_by_radius(gt, est, positions, 0.7)) == [(0, 0), (1, 1)]
    assert link_by_radius(gt, est, positions, 0.5) == [(1, 1)]


def test_links_count_id_changes_and_majorities_the_same_for_both_rules():
    links = IdLinks()
    for frame in ({7: 1}, {7: 1, 8: 2}, {9: 1}, {}, {7: 1, 9: 2}, {9: 2}):
        links.add(frame)
    assert links.id_changes(1) == 2 and links.id_changes(2) == 1  # 7 -> 9 -> 7 ; 8 -> 9
    assert links.majority() == {7: 1, 8: 2, 9: 2}  # 9: once on 1, twice on 2
    assert links.id_switches([1, 2]) == {1: {7, 9}, 2: {8, 9}} and links.merges() == {9: {1, 2}}
    assert links.output_for(2, range(0, 3)) == {8}
    tie = IdLinks()
    tie.add({5: 3})
    tie.add({5: 4})
    assert tie.majority() == {5: 3}  # a tie goes to the first link
    assert len(links.per_frame) == 6
