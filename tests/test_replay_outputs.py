"""Output encoders: SceneUpdate boxes + labels coloured by state, deletions; a whole BlockResult."""

from __future__ import annotations

import numpy as np

from data_schemas import topics as T
from data_schemas.outputs import STATE_COLORS, ObjectSceneEncoder, write_block_result
from data_schemas.reader import McapFile
from data_schemas.records import ObjectState
from data_schemas.writer import McapWriter
from scenevggt.block_types import BlockResult, FramePose


def _obj(oid, state, cls="chair", lo=(0.0, 0.0, 0.0), hi=(1.0, 2.0, 0.5)):
    pos = tuple((a + b) / 2 for a, b in zip(lo, hi))
    return ObjectState(oid, cls, state, 0.75, pos, lo, hi, 0, 10)


def test_scene_update_boxes_labels_colours_and_deletions():
    enc = ObjectSceneEncoder()
    first = enc.update(100, [_obj(1, "RECENT"), _obj(2, "RETAINED", "person")])
    assert [e.id for e in first.entities] == ["object/1", "object/2"] and not first.deletions
    e1 = first.entities[0]
    assert e1.frame_id == T.WORLD_FRAME and e1.timestamp.ToNanoseconds() == 100
    cube = e1.cubes[0]
    assert (cube.pose.position.x, cube.pose.position.y, cube.pose.position.z) == (0.5, 1.0, 0.25)
    assert (cube.size.x, cube.size.y, cube.size.z) == (1.0, 2.0, 0.5)
    assert (cube.color.r, cube.color.g, cube.color.b) == STATE_COLORS["RECENT"][:3]
    assert (first.entities[1].cubes[0].color.r, first.entities[1].cubes[0].color.g) == STATE_COLORS["RETAINED"][:2]
    assert e1.texts[0].text == "chair 1" and e1.texts[0].billboard
    # object 2 turns REMOVED, object 1 vanishes from the list, object 3 appears
    second = enc.update(200, [_obj(2, "REMOVED", "person"), _obj(3, "RECENT", "bag", hi=(0.0, 0.0, 0.0))])
    assert sorted(d.id for d in second.deletions) == ["object/1", "object/2"]
    assert all(d.timestamp.ToNanoseconds() == 200 for d in second.deletions)
    assert [e.id for e in second.entities] == ["object/3"]
    assert second.entities[0].cubes[0].size.x == 0.05  # degenerate box stays visible
    assert not enc.update(300, [_obj(3, "RECENT", "bag")]).deletions


def test_write_block_result_round_trips(tmp_path, assert_valid_mcap):
    ids = np.zeros((4, 6), dtype=np.uint16)
    ids[1, 2] = 7
    poses = [FramePose(i, 1000 + i, np.eye(4), np.eye(4), ids if i == 1 else None) for i in range(2)]
    result = BlockResult(0, 1001, poses, np.ones((3, 3), np.float32), np.full((3, 3), 9, np.uint8), np.eye(4),
                         [_obj(1, "RECENT")], [], [], {"stage_s": 0.5})
    out = tmp_path / "o.mcap"
    with McapWriter(out, {"x": "y"}, metadata_name=T.REPLAY_METADATA) as w:
        n = write_block_result(w, result, ObjectSceneEncoder())
    assert_valid_mcap(out)
    msgs = list(McapFile(out).messages())
    assert n == len(msgs) == 3 * 2 + 1 + 6
    diag = next(m for m in msgs if m.topic == T.DIAGNOSTICS).message
    assert diag["stage_s"] == 0.5 and diag["block_index"] == 0 and diag["timestamp_ns"] == 1001
    cloud = next(m for m in msgs if m.topic == T.MAP_POINTS).message
    assert cloud.frame_id == T.WORLD_FRAME and len(cloud.data) == 3 * cloud.point_stride


def test_foxglove_layout_names_only_contract_topics():
    import json
    from pathlib import Path

    layout = json.loads((Path(__file__).resolve().parents[1] / "foxglove_layout.json").read_text())
    panels = layout["configById"]
    three_d = panels["3D!scenevggt"]
    assert three_d["followTf"] == T.CAMERA_BODY_FRAME and three_d["layers"]["grid"]["frameId"] == T.MAP_FRAME
    assert set(three_d["topics"]) <= set(T.TOPICS)
    assert panels["Image!scenevggt"]["imageMode"]["imageTopic"] == T.COLOR_IMAGE
    assert all(p["value"].startswith(T.POSE_RAW + ".") for p in panels["Plot!scenevggt"]["paths"])
    assert panels["RawMessages!scenevggt"]["topicPath"] == T.OBJECT_STATES + ".objects"

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
