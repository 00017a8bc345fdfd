"""What Foxglove / Lichtblick need from our files, checked without a browser: the JSON-Schema subset they
read, files written before that rule, the z-up frame tree, trajectories, the bounded map, the SE3 fit."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from data_schemas import topics as T
from data_schemas.json_messages import (JSON_SCHEMAS, decode_change_events, decode_imu, decode_json,
                                        decode_object_states, decode_seat_answers, encode_json, imu_message,
                                        object_states_message, seat_answers_message, change_events_message)
from data_schemas.messages import decode_frame_transforms, decode_point_cloud, decode_pose
from data_schemas.reader import McapFile
from data_schemas.errors import ContractError
from data_schemas.records import ChangeEvent, ImuSample, ObjectState, SeatAnswer
from data_schemas.schema_subset import foxglove_schema_problems
from data_schemas.transforms import quat_to_matrix
from data_schemas.viewer_frames import T_OPTICAL_BODY, MapAccumulator, TrajectoryEncoder, map_from_world
from scenevggt.eval.alignment_export import groundtruth_fit
from replay_testkit import PLANTED_OFFSET, make_input, replay_to

# The schemas as written before this change (type arrays): what files already on disk carry.
_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_NULLABLE = {"type": ["number", "null"]}
OLD_SCHEMAS = {
    "scenevggt.ObjectStates": {"title": "scenevggt.ObjectStates", "type": "object", "properties": {
        "timestamp_ns": {"type": "integer"}, "block_index": {"type": "integer"}, "objects": {"type": "array", "items": {
            "type": "object", "properties": {
                "object_id": {"type": "integer"}, "class_name": {"type": "string"}, "state": {"type": "string"},
                "confidence": {"type": "number"}, "position": _VEC3, "box_min": _VEC3, "box_max": _VEC3,
                "first_seen_ns": {"type": "integer"}, "last_seen_ns": {"type": "integer"},
                "distance_m": _NULLABLE, "bearing_deg": _NULLABLE}}}}},
    "scenevggt.ChangeEvents": {"title": "scenevggt.ChangeEvents", "type": "object", "properties": {
        "timestamp_ns": {"type": "integer"}, "events": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp_ns": {"type": "integer"}, "object_id": {"type": "integer"}, "class_name": {"type": "string"},
            "kind": {"type": "string"}, "position": {"type": ["array", "null"], "items": {"type": "number"}},
            "detail": {"type": "string"}}}}}},
    "scenevggt.SeatAnswers": {"title": "scenevggt.SeatAnswers", "type": "object", "properties": {
        "timestamp_ns": {"type": "integer"}, "seats": {"type": "array", "items": {"type": "object", "properties": {
            "seat_id": {"type": "integer"}, "class_name": {"type": "string"}, "status": {"type": "string"},
            "position": _VEC3, "distance_m": _NULLABLE, "bearing_deg": _NULLABLE,
            "occupant_ids": {"type": "array", "items": {"type": "integer"}}}}}}},
}
_OPTIONAL = {"objects": ("distance_m", "bearing_deg"), "seats": ("distance_m", "bearing_deg"), "events": ("position",)}


@pytest.mark.parametrize("name", sorted(JSON_SCHEMAS))
def test_every_schema_we_write_is_in_the_viewer_subset(name):
    assert foxglove_schema_problems(JSON_SCHEMAS[name], name) == []


def test_the_subset_checker_rejects_what_the_viewer_rejects():
    assert foxglove_schema_problems(OLD_SCHEMAS["scenevggt.SeatAnswers"], "s") == [
        "s.seats[].distance_m: type must be one string of boolean, string, number, integer, object or array, "
        "got ['number', 'null']",
        "s.seats[].bearing_deg: type must be one string of boolean, string, number, integer, object or array, "
        "got ['number', 'null']"]
    assert foxglove_schema_problems(OLD_SCHEMAS["scenevggt.ChangeEvents"], "e") == [
        "e.events[].position: type must be one string of boolean, string, number, integer, object or array, "
        "got ['array', 'null']"]
    nested = {"type": "object", "properties": {"m": {"type": "array", "items": {"type": "array"}},
                                               "u": {}, "o": {"oneOf": [{"const": "a"}]},
                                               "b": {"type": "string", "contentEncoding": "base32"}}}
    assert foxglove_schema_problems(nested, "n") == [
        "n.m[]: array items need one type of boolean, string, number, integer or object, got 'array'",
        "n.u: type must be one string of boolean, string, number, integer, object or array, got None",
        "n.o: oneOf alternatives must all be number consts",
        "n.b: contentEncoding 'base32' (only base64)"]
    assert foxglove_schema_problems({"type": "array"}, "r") == ["r: expected \"type\": \"object\", got 'array'"]


def test_unknown_values_are_left_out_and_read_back_as_none():
    obj = ObjectState(4, "chair", "RECENT", 0.5, (1.0, 2.0, 3.0), (0.5, 1.5, 2.5), (1.5, 2.5, 3.5), 1, 2,
                      distance_m=None, bearing_deg=float("nan"))
    seat = SeatAnswer(1, "chair", "free", (1.0, 0.0, 2.0), None, None, [])
    event = ChangeEvent(5, 4, "chair", "removed", None, "gone")
    imu = ImuSample(6, (0.0, -9.8, 0.1), None)
    for name, message in (("scenevggt.ObjectStates", object_states_message(9, [obj], 3)),
                          ("scenevggt.SeatAnswers", seat_answers_message(9, [seat])),
                          ("scenevggt.ChangeEvents", change_events_message(9, [event])),
                          ("scenevggt.Imu", imu_message(imu))):
        data = encode_json(message)
        assert b"null" not in data, name
        jsonschema.Draft7Validator(JSON_SCHEMAS[name]).validate(json.loads(data))
    [back] = decode_object_states(decode_json(encode_json(object_states_message(9, [obj]))))
    assert back.distance_m is None and back.bearing_deg is None and back.position == (1.0, 2.0, 3.0)
    assert decode_seat_answers(decode_json(encode_json(seat_answers_message(9, [seat])))) == [seat]
    assert decode_change_events(decode_json(encode_json(change_events_message(9, [event])))) == [event]
    assert decode_imu(decode_json(encode_json(imu_message(imu)))) == imu


def _with_nulls(topic_kind: str, message: dict) -> dict:
    """What the old writer wrote: every optional field present, null when unknown."""
    items = message.get(topic_kind, [])
    for item in items:
        for key in _OPTIONAL[topic_kind]:
            item.setdefault(key, None)
    return message


def _write_old_format_copy(src, dst) -> None:
    """`src` rewritten as a file from before the change: the old schemas (type arrays) and nulls."""
    kinds = {"scenevggt.ObjectStates": "objects", "scenevggt.SeatAnswers": "seats", "scenevggt.ChangeEvents": "events"}
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out)
        writer.start(profile="", library="scenevggt-test-old-format")
        schema_ids, channel_ids = {}, {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            name = schema.name if schema else ""
            if channel.id not in channel_ids:
                if name not in schema_ids:
                    data = json.dumps(OLD_SCHEMAS[name]).encode() if name in OLD_SCHEMAS else schema.data
                    schema_ids[name] = writer.register_schema(name, schema.encoding, data)
                channel_ids[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                                  schema_ids[name], dict(channel.metadata))
            data = message.data
            if name in kinds:
                data = json.dumps(_with_nulls(kinds[name], json.loads(data))).encode()
            writer.add_message(channel_ids[channel.id], message.log_time, data, message.publish_time, message.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()


def test_files_written_before_the_change_still_read(tmp_path):
    from scenevggt.diff.compare import diff_files
    from scenevggt.eval.evaluate import evaluate
    from scenevggt.eval.seat_answers_file import answer_at

    source = make_input(tmp_path / "in.mcap", with_gt_objects=True)
    new = tmp_path / "new.mcap"
    replay_to(source, new)
    old = tmp_path / "old.mcap"
    _write_old_format_copy(new, old)
    raw = b"".join(m.data for _, c, m in make_reader(open(old, "rb")).iter_messages(topics=[T.OBJECT_STATES]))
    assert b'"distance_m": null' in raw  # the fixture really is the old format
    report = diff_files(new, old)
    for section in ("object states", "change events", "seats"):
        [s] = [s for s in report.sections if s.name == section]
        assert s.ok and "identical" in s.summary, (section, s.summary)
    assert answer_at(old) == answer_at(new)
    new_report, _, _ = evaluate(new, source)
    old_report, _, _ = evaluate(old, source)
    assert old_report["objects"] == new_report["objects"] and new_report["objects"]["gt_objects"] > 0


def test_map_frame_is_z_up_with_the_first_view_along_x():
    level = np.eye(4)  # an OpenCV camera looking level along world +z, world y down
    R = map_from_world(level)[:3, :3]
    np.testing.assert_allclose(R @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # view direction -> map +x
    np.testing.assert_allclose(R @ [0, -1, 0], [0, 0, 1], atol=1e-12)  # camera up -> map +z
    a = np.radians(30)  # the same camera yawed by 30 degrees about the (down) y axis: still z up, x forward
    yawed = np.eye(4)
    yawed[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    R = map_from_world(yawed)[:3, :3]
    np.testing.assert_allclose(R @ yawed[:3, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(R @ [0, -1, 0], [0, 0, 1], atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    down = np.eye(4)  # looking straight down (view along world +y): falls back to the camera's axes
    down[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    R = map_from_world(down)[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ down[:3, 1], [0, 0, -1], atol=1e-12)


def test_body_frame_x_is_the_view_direction_and_trajectory_keeps_first_and_last():
    np.testing.assert_allclose(T_OPTICAL_BODY[:3, :3] @ [1, 0, 0], [0, 0, 1])  # body x = optical z (forward)
    np.testing.assert_allclose(T_OPTICAL_BODY[:3, :3] @ [0, 0, 1], [0, -1, 0])  # body z = optical -y (up)
    trajectory = TrajectoryEncoder(T.WORLD_FRAME, max_poses=10)
    for i in range(25):
        pose = np.eye(4)
        pose[:3, 3] = [i, 0, 0]
        trajectory.add(pose)
    msg = trajectory.message(7)
    assert msg.frame_id == T.WORLD_FRAME and msg.timestamp.ToNanoseconds() == 7
    xs = [p.position.x for p in msg.poses]
    assert len(xs) == 10 and xs[0] == 0 and xs[-1] == 24 and xs == sorted(xs)
    o = msg.poses[0].orientation
    np.testing.assert_allclose(quat_to_matrix([o.x, o.y, o.z, o.w]) @ [1, 0, 0], [0, 0, 1], atol=1e-12)


def test_accumulated_map_is_bounded_deterministic_and_due_every_n_blocks():
    acc = MapAccumulator(max_points=250, every_blocks=3)
    due = []
    for block in range(7):
        acc.add(np.full((100, 3), block, np.float32), np.full((100, 3), block, np.uint8))
        due.append(acc.due)
        if acc.due:
            acc.message(block)
    assert due == [False, False, True, False, False, True, False] and acc.unpublished
    assert len(acc.points) <= 250 and acc.stride == 4
    assert set(np.unique(acc.points[:, 0])) == set(range(7))  # every block is still represented
    xyz, rgb = decode_point_cloud(acc.message(9))
    np.testing.assert_array_equal(xyz, acc.points) and not acc.unpublished
    with pytest.raises(ValueError):
        MapAccumulator(max_points=0)


def test_groundtruth_fit_recovers_a_known_rigid_offset():
    a = np.radians(20)
    T_gtworld_world = np.eye(4)
    T_gtworld_world[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    T_gtworld_world[:3, 3] = [1.0, -2.0, 0.5]
    pairs = []
    for i in range(6):
        est = np.eye(4)
        est[:3, 3] = [0.3 * i, np.sin(i), 0.1 * i * i]
        pairs.append((i, est, T_gtworld_world @ est))
    T_world_gtworld, errors = groundtruth_fit(pairs)
    np.testing.assert_allclose(T_world_gtworld, np.linalg.inv(T_gtworld_world), atol=1e-9)
    assert [t for t, _, _ in errors] == list(range(6)) and max(e for _, e, _ in errors) < 1e-9
    assert max(r for _, _, r in errors) < 1e-5
    assert groundtruth_fit(pairs[:2]) is None


def test_replay_writes_the_viewer_channels(tmp_path):
    source = make_input(tmp_path / "in.mcap", frames=12)
    out = tmp_path / "out.mcap"
    replay_to(source, out)
    file = McapFile(out)
    msgs = {}
    for m in file.messages():
        msgs.setdefault(m.topic, []).append(m)
    first, last = msgs[T.POSE_RAW][0].log_time_ns, msgs[T.POSE_RAW][-1].log_time_ns
    [static] = msgs[T.TF_STATIC]
    edges = {(p, c) for p, c, _ in decode_frame_transforms(static.message)}
    assert static.log_time_ns == first and edges == {(T.MAP_FRAME, T.WORLD_FRAME), (T.CAMERA_FRAME, T.CAMERA_BODY_FRAME)}
    # the scripted estimate is ground truth + PLANTED_OFFSET: the fit puts gt_world at that offset in world
    [gt_tf] = msgs[T.TF_GROUNDTRUTH]
    [(parent, child, T_world_gtworld)] = decode_frame_transforms(gt_tf.message)
    assert (parent, child, gt_tf.log_time_ns) == (T.WORLD_FRAME, T.GT_WORLD_FRAME, first)
    np.testing.assert_allclose(T_world_gtworld[:3, 3], PLANTED_OFFSET, atol=1e-6)
    np.testing.assert_allclose(T_world_gtworld[:3, :3], np.eye(3), atol=1e-6)
    errors = [m.message for m in msgs[T.POSE_ERROR]]
    assert len(errors) == 12 and max(e["translation_m"] for e in errors) < 1e-6
    # trajectories: one message per block (3 blocks of 4), the last with every pose
    for topic in (T.TRAJECTORY_RAW, T.TRAJECTORY_SMOOTHED, T.TRAJECTORY_GT):
        assert [len(m.message.poses) for m in msgs[topic]] == [4, 8, 12], topic
    assert msgs[T.TRAJECTORY_GT][0].message.frame_id == T.GT_WORLD_FRAME
    last_raw = msgs[T.TRAJECTORY_RAW][-1].message.poses[-1].position
    np.testing.assert_allclose([last_raw.x, last_raw.y, last_raw.z], decode_pose(msgs[T.POSE_RAW][-1].message)[:3, 3],
                               atol=1e-6)
    # the accumulated map, once at the end (3 blocks < MAP_EVERY_BLOCKS), holds every block's points
    [acc] = msgs[T.MAP_ACCUMULATED]
    per_block = np.concatenate([decode_point_cloud(m.message)[0] for m in msgs[T.MAP_POINTS]])
    assert acc.log_time_ns == last
    np.testing.assert_array_equal(decode_point_cloud(acc.message)[0], per_block)


def test_a_moves_old_place_is_a_typed_field_and_old_files_are_still_read():
    moved = ChangeEvent(5, 9, "backpack", "moved", (2.0, 0.0, 3.0), "from_chair=3;to_chair=4", (1.0, 0.0, 3.5))
    message = change_events_message(9, [moved])
    jsonschema.Draft7Validator(JSON_SCHEMAS["scenevggt.ChangeEvents"]).validate(json.loads(encode_json(message)))
    assert decode_change_events(decode_json(encode_json(message))) == [moved]
    # written before the field existed: the old place only inside the detail string
    old = {"timestamp_ns": 9, "events": [
        {"timestamp_ns": 5, "object_id": 9, "class_name": "backpack", "kind": "moved", "position": [2.0, 0.0, 3.0],
         "detail": "from_chair=3;to_chair=4;from=1.000,0.000,3.500;to=2.000,0.000,3.000"},
        {"timestamp_ns": 6, "object_id": 4, "class_name": "chair", "kind": "removed", "detail": "from=1,2,3"}]}
    back = decode_change_events(old)
    assert back[0].from_position == (1.0, 0.0, 3.5) and back[1].from_position is None
    old["events"][0]["detail"] = "from=1,2"
    with pytest.raises(ContractError, match="object 9: detail 'from=1,2' is not 'from=x,y,z'"):
        decode_change_events(old)
