"""Encoders for a replay's output channels: what one pipeline block result becomes in the MCAP.

Per frame (log time = the frame's capture time), in this order so that Foxglove has the transform
before the data that uses it: TF (world -> camera), POSE_RAW, POSE_SMOOTHED, OUT_INSTANCE_IMAGE.
Per block (log time = the block's last frame time): MAP_POINTS, OBJECTS_SCENE, OBJECT_STATES,
CHANGE_EVENTS, SEATS, DIAGNOSTICS (the only non-deterministic channel).

For viewers (`viewer_frames`; the README's "Foxglove" section draws the tree): TF_STATIC once before the
first frame's TF; per block TRAJECTORY_RAW / _SMOOTHED / _GT (the path so far) and, every
MAP_EVERY_BLOCKS blocks, MAP_ACCUMULATED; after the last block MAP_ACCUMULATED again, TF_GROUNDTRUTH
and POSE_ERROR (these two are stamped with the first frame's and each frame's time, written last because
the fit needs the whole run), and POSE_FINAL per frame with TRAJECTORY_FINAL once (the poses as the
pipeline's last state has them: a pose graph may have moved them after they were emitted).

Objects in the 3D scene: one entity `object/<id>` per object (a box plus a billboard label) in the world
frame, coloured by state: RECENT green, RETAINED amber. An object that turns REMOVED, or that no longer
appears in the object list, is deleted from the scene (a SceneEntityDeletion with its id) — it is gone
from the room; the OBJECT_STATES / CHANGE_EVENTS channels still say when and why.

This module knows nothing about the pipeline package: it takes duck-typed results (attributes of
`scenevggt.pipeline.BlockResult` / `FramePose`) so the dependency direction stays data_schemas <- scenevggt.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

import numpy as np
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive

from . import topics as T
from .json_messages import change_events_message, object_states_message, seat_answers_message
from .messages import INSTANCE_ENCODING, frame_transforms, point_cloud, pose_in_frame, raw_image
from .records import ObjectState
from .viewer_frames import MapAccumulator, TrajectoryEncoder, groundtruth_transform, map_from_world, static_transforms

# RGBA in [0, 1]
STATE_COLORS: dict[str, tuple[float, float, float, float]] = {
    "RECENT": (0.20, 0.80, 0.25, 0.55),
    "RETAINED": (1.00, 0.65, 0.00, 0.45),
    "REMOVED": (0.90, 0.10, 0.10, 0.40),
}
MIN_BOX_SIZE_M = 0.05  # a degenerate box (one point) is still visible
LABEL_FONT_SIZE = 12.0
LABEL_LIFT_M = 0.1
LABEL_LIFT_SMALL_M = 0.6
SMALL_OBJECT_M = 0.5

PER_FRAME_TOPICS = (T.TF_STATIC, T.TF, T.POSE_RAW, T.POSE_SMOOTHED, T.OUT_INSTANCE_IMAGE)
PER_BLOCK_TOPICS = (T.MAP_POINTS, T.OBJECTS_SCENE, T.OBJECT_STATES, T.CHANGE_EVENTS, T.SEATS, T.DIAGNOSTICS,
                    T.TRAJECTORY_RAW, T.TRAJECTORY_SMOOTHED, T.TRAJECTORY_GT, T.MAP_ACCUMULATED)
FINAL_TOPICS = (T.TF_GROUNDTRUTH, T.POSE_ERROR, T.POSE_FINAL, T.TRAJECTORY_FINAL)
OUTPUT_TOPICS = PER_FRAME_TOPICS + PER_BLOCK_TOPICS + FINAL_TOPICS


def entity_id(object_id: int) -> str:
    return f"object/{int(object_id)}"


def object_label(obj: ObjectState) -> str:
    """Short, so labels stay readable in the 3D view; state and confidence are in the colour and the
    object-states panel."""
    return f"{obj.class_name} {obj.object_id}"


def _object_entity(timestamp_ns: int, obj: ObjectState) -> SceneEntity:
    lo = np.asarray(obj.box_min, dtype=np.float64)
    hi = np.asarray(obj.box_max, dtype=np.float64)
    centre = (lo + hi) / 2.0
    size = np.maximum(hi - lo, MIN_BOX_SIZE_M)
    r, g, b, a = STATE_COLORS.get(obj.state, (0.6, 0.6, 0.6, 0.4))
    entity = SceneEntity(frame_id=T.WORLD_FRAME, id=entity_id(obj.object_id), frame_locked=False)
    entity.timestamp.FromNanoseconds(int(timestamp_ns))
    cube = CubePrimitive()
    cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = (float(v) for v in centre)
    cube.pose.orientation.w = 1.0
    cube.size.x, cube.size.y, cube.size.z = (float(v) for v in size)
    cube.color.r, cube.color.g, cube.color.b, cube.color.a = r, g, b, a
    entity.cubes.append(cube)
    text = TextPrimitive(billboard=True, font_size=LABEL_FONT_SIZE, scale_invariant=True, text=object_label(obj))
    # label above the box (world y points down: the box's min y is its top); a small object (a bag on a
    # chair, a laptop on a table) lifts its label higher, clear of the label of what it stands on
    lift = LABEL_LIFT_SMALL_M if (hi[1] - lo[1]) < SMALL_OBJECT_M else LABEL_LIFT_M
    text.pose.position.x, text.pose.position.y, text.pose.position.z = (float(centre[0]), float(lo[1]) - lift,
                                                                        float(centre[2]))
    text.pose.orientation.w = 1.0
    text.color.r, text.color.g, text.color.b, text.color.a = r, g, b, 1.0
    entity.texts.append(text)
    for key, value in (("class", obj.class_name), ("state", obj.state), ("object_id", str(obj.object_id))):
        kv = entity.metadata.add()
        kv.key, kv.value = key, value
    return entity


class ViewerChannels:
    """Stateful: what the viewer channels need from earlier frames and blocks (see `viewer_frames`)."""

    def __init__(self) -> None:
        self.T_map_world: np.ndarray | None = None
        self.raw = TrajectoryEncoder(T.WORLD_FRAME)
        self.smoothed = TrajectoryEncoder(T.WORLD_FRAME)
        self.gt = TrajectoryEncoder(T.GT_WORLD_FRAME)
        self.map = MapAccumulator()
        self.gt_by_time: dict[int, np.ndarray] = {}
        self.raw_by_time: dict[int, np.ndarray] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None

    def add_ground_truth(self, timestamp_ns: int, T_gtworld_camera: np.ndarray | None) -> None:
        """The input frame's ground-truth pose (replay feeds it as each frame goes into the pipeline)."""
        if T_gtworld_camera is not None:
            self.gt_by_time[int(timestamp_ns)] = np.asarray(T_gtworld_camera, dtype=np.float64)
            self.gt.add(T_gtworld_camera)

    def frame_messages(self, frame_pose: Any, topics: set[str] | None) -> list[tuple[str, Any, int]]:
        t = int(frame_pose.timestamp_ns)
        out: list[tuple[str, Any, int]] = []
        if self.T_map_world is None:
            self.T_map_world = map_from_world(frame_pose.T_world_camera_raw)
            self.first_ns = t
            if _enabled(T.TF_STATIC, topics):
                out.append((T.TF_STATIC, static_transforms(t, self.T_map_world), t))
        self.last_ns = t
        self.raw.add(frame_pose.T_world_camera_raw)
        self.smoothed.add(frame_pose.T_world_camera_smoothed)
        self.raw_by_time[t] = np.asarray(frame_pose.T_world_camera_raw, dtype=np.float64)
        return out

    def block_messages(self, result: Any, topics: set[str] | None) -> list[tuple[str, Any, int]]:
        t = int(result.timestamp_ns)
        out: list[tuple[str, Any, int]] = []
        for topic, trajectory in ((T.TRAJECTORY_RAW, self.raw), (T.TRAJECTORY_SMOOTHED, self.smoothed),
                                  (T.TRAJECTORY_GT, self.gt)):
            if trajectory.poses and _enabled(topic, topics):
                out.append((topic, trajectory.message(t), t))
        self.map.add(result.map_points, result.map_colors)
        if self.map.due and _enabled(T.MAP_ACCUMULATED, topics):
            out.append((T.MAP_ACCUMULATED, self.map.message(t), t))
        return out

    def matched_poses(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """(time, T_world_camera raw, T_gtworld_camera) for every output frame that has ground truth."""
        return [(t, self.raw_by_time[t], self.gt_by_time[t]) for t in sorted(self.raw_by_time) if t in self.gt_by_time]

    def final_messages(self, topics: set[str] | None, T_world_gtworld: np.ndarray | None = None,
                       errors: Sequence[tuple[int, float, float]] = (),
                       final_poses: Sequence[tuple[int, np.ndarray]] = ()) -> list[tuple[str, Any, int]]:
        """After the last block: the accumulated map if not just sent, the ground-truth fit when given
        (`errors`: time, translation m, rotation deg per frame), and the final poses (time, T_world_camera)."""
        out: list[tuple[str, Any, int]] = []
        if self.first_ns is None or self.last_ns is None:  # no frame yet (both are set by the first one)
            return out
        if self.map.unpublished and _enabled(T.MAP_ACCUMULATED, topics):
            out.append((T.MAP_ACCUMULATED, self.map.message(self.last_ns), self.last_ns))
        if T_world_gtworld is not None and _enabled(T.TF_GROUNDTRUTH, topics):
            out.append((T.TF_GROUNDTRUTH, groundtruth_transform(self.first_ns, T_world_gtworld), self.first_ns))
        if _enabled(T.POSE_ERROR, topics):
            for t, trans, rot in errors:
                out.append((T.POSE_ERROR, {"timestamp_ns": int(t), "translation_m": float(trans),
                                           "rotation_deg": float(rot)}, int(t)))
        path = TrajectoryEncoder(T.WORLD_FRAME)
        for t, pose in final_poses:
            path.add(pose)
            if _enabled(T.POSE_FINAL, topics):
                out.append((T.POSE_FINAL, pose_in_frame(int(t), T.WORLD_FRAME, pose), int(t)))
        if path.poses and _enabled(T.TRAJECTORY_FINAL, topics):
            out.append((T.TRAJECTORY_FINAL, path.message(self.last_ns), self.last_ns))
        return out


class ObjectSceneEncoder:
    """Stateful: remembers which entities are on screen so vanished / removed objects get deletions."""

    def __init__(self) -> None:
        self.shown: set[int] = set()

    def update(self, timestamp_ns: int, objects: Iterable[ObjectState]) -> SceneUpdate:
        msg = SceneUpdate()
        visible = {}
        for obj in objects:
            if obj.state != "REMOVED":
                visible[int(obj.object_id)] = obj
        for object_id in sorted(self.shown - visible.keys()):
            deletion = msg.deletions.add()
            deletion.timestamp.FromNanoseconds(int(timestamp_ns))
            deletion.type = SceneEntityDeletion.MATCHING_ID
            deletion.id = entity_id(object_id)
        for object_id in sorted(visible):
            msg.entities.append(_object_entity(timestamp_ns, visible[object_id]))
        self.shown = set(visible)
        return msg


def _enabled(topic: str, topics: set[str] | None) -> bool:
    return topics is None or topic in topics


def frame_output_messages(frame_pose: Any, topics: set[str] | None = None,
                          viewer: ViewerChannels | None = None) -> list[tuple[str, Any, int]]:
    """(topic, message, log_time_ns) for one FramePose, transforms first."""
    t = int(frame_pose.timestamp_ns)
    out: list[tuple[str, Any, int]] = viewer.frame_messages(frame_pose, topics) if viewer is not None else []
    if _enabled(T.TF, topics):
        out.append((T.TF, frame_transforms(t, T.WORLD_FRAME, T.CAMERA_FRAME, frame_pose.T_world_camera_raw), t))
    if _enabled(T.POSE_RAW, topics):
        out.append((T.POSE_RAW, pose_in_frame(t, T.WORLD_FRAME, frame_pose.T_world_camera_raw), t))
    if _enabled(T.POSE_SMOOTHED, topics):
        out.append((T.POSE_SMOOTHED, pose_in_frame(t, T.WORLD_FRAME, frame_pose.T_world_camera_smoothed), t))
    ids = getattr(frame_pose, "instance_ids", None)
    if ids is not None and _enabled(T.OUT_INSTANCE_IMAGE, topics):
        out.append((T.OUT_INSTANCE_IMAGE,
                    raw_image(t, T.CAMERA_FRAME, np.asarray(ids, dtype=np.uint16), INSTANCE_ENCODING), t))
    return out


def diagnostics_message(timestamp_ns: int, block_index: int, values: dict[str, Any]) -> dict[str, Any]:
    msg = {str(k): v for k, v in sorted(values.items())}
    msg["timestamp_ns"] = int(timestamp_ns)
    msg["block_index"] = int(block_index)
    return msg


def block_output_messages(result: Any, scene: ObjectSceneEncoder, topics: set[str] | None = None,
                          extra_diagnostics: dict[str, Any] | None = None,
                          viewer: ViewerChannels | None = None) -> list[tuple[str, Any, int]]:
    """(topic, message, log_time_ns) for the per-block channels of one BlockResult."""
    t = int(result.timestamp_ns)
    out: list[tuple[str, Any, int]] = []
    if _enabled(T.MAP_POINTS, topics):
        out.append((T.MAP_POINTS, point_cloud(t, T.WORLD_FRAME, result.map_points, result.map_colors), t))
    update = scene.update(t, result.objects)  # always advance the encoder state, even if the topic is off
    if _enabled(T.OBJECTS_SCENE, topics):
        out.append((T.OBJECTS_SCENE, update, t))
    if _enabled(T.OBJECT_STATES, topics):
        out.append((T.OBJECT_STATES, object_states_message(t, list(result.objects), result.block_index), t))
    if _enabled(T.CHANGE_EVENTS, topics):
        out.append((T.CHANGE_EVENTS, change_events_message(t, list(result.events)), t))
    if _enabled(T.SEATS, topics):
        out.append((T.SEATS, seat_answers_message(t, list(result.seats)), t))
    if _enabled(T.DIAGNOSTICS, topics):
        values = dict(result.diagnostics or {})
        values.update(extra_diagnostics or {})
        out.append((T.DIAGNOSTICS, diagnostics_message(t, result.block_index, values), t))
    if viewer is not None:
        out.extend(viewer.block_messages(result, topics))
    return out


def write_block_result(writer: Any, result: Any, scene: ObjectSceneEncoder, *, topics: set[str] | None = None,
                       before_frame: Callable[[int], None] | None = None,
                       extra_diagnostics: dict[str, Any] | None = None, viewer: ViewerChannels | None = None) -> int:
    """Write a whole BlockResult through an McapWriter; returns the number of messages written.

    `before_frame(t_ns)` runs before each frame's messages (replay uses it to interleave copied input
    images in log-time order).
    """
    count = 0
    for frame_pose in sorted(result.frames, key=lambda f: int(f.timestamp_ns)):
        if before_frame is not None:
            before_frame(int(frame_pose.timestamp_ns))
        for topic, message, t in frame_output_messages(frame_pose, topics, viewer):
            writer.write(topic, message, t)
            count += 1
    for topic, message, t in block_output_messages(result, scene, topics, extra_diagnostics, viewer):
        writer.write(topic, message, t)
        count += 1
    return count
