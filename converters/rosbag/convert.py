"""ROS 1 / ROS 2 bag -> MCAP in our contract (colour, depth, calibrations, IMU, ground truth from tf).

Data time is each message's header.stamp (the bag's record time is later and jittery). Two passes: the
first reads only tf (and the first camera_info / image) to learn the fixed frame tree, the second converts.
Defaults fit the TUM RGB-D bags; every topic and the ground-truth frames can be set for other bags.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from converters.common import CONVERTER_VERSION, ConversionReport, progress
from data_schemas import CONTRACT_VERSION
from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.atomic import input_files
from data_schemas.association import associate
from data_schemas.json_messages import imu_message
from data_schemas.messages import (DEPTH_METRES, calibration, compressed_image, depth_image_metres,
                                   depth_image_millimetres, frame_transforms, pose_in_frame)
from data_schemas.records import CameraIntrinsics, ImuSample
from data_schemas.writer import McapWriter
from data_schemas.errors import InputError

from .bag import describe_topics, open_bag, topics_of
from .images import compressed_color, depth_array, raw_color_to_png
from .tf_tree import FixedTree, strip_frame, transform_matrix
from .reorder import DEFAULT_WINDOW_NS, StampOrder
from .topic_map import TopicMap

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMU_TYPE = "sensor_msgs/msg/Imu"
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
GT_OFFSETS = ("auto", "tf", "none")
PAIR_MAX_DT_NS = 20_000_000  # TUM associate.py's 0.02 s, only for the report's pair count


def stamp_of(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def intrinsics_of(msg, where: str) -> CameraIntrinsics:
    K = np.asarray(getattr(msg, "k", None) if hasattr(msg, "k") else msg.K, dtype=np.float64).reshape(-1)
    D = np.asarray(getattr(msg, "d", None) if hasattr(msg, "d") else msg.D, dtype=np.float64).reshape(-1)
    if K.size != 9 or not (K[0] > 0 and K[4] > 0):
        raise InputError(f"{where}: camera_info has no calibration (K = {K.tolist()})")
    return CameraIntrinsics(int(msg.width), int(msg.height), float(K[0]), float(K[4]), float(K[2]), float(K[5]),
                            str(msg.distortion_model or "plumb_bob"), tuple(float(v) for v in D))


def _sized(intr: CameraIntrinsics, width: int, height: int) -> CameraIntrinsics:
    """camera_info for the image actually stored (some drivers leave width/height 0)."""
    if intr.width == 0 or intr.height == 0:
        return CameraIntrinsics(width, height, intr.fx, intr.fy, intr.cx, intr.cy, intr.distortion_model,
                                intr.distortion)
    if (intr.width, intr.height) != (width, height):
        return intr.scaled(width, height)
    return intr


@dataclass
class _Plan:
    """What pass 1 learned: which topics to read, the GT offset, first calibrations, notes."""

    topics: dict[str, str]  # role -> bag topic (only roles present)
    color_type: str
    camera_frame: str
    gt_offset: np.ndarray | None  # T_child_camera, None when there is no ground truth
    gt_messages: int
    color_info: CameraIntrinsics
    depth_info: CameraIntrinsics | None
    notes: list[str]


def _first(reader, topic: str):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:  # rosbags reads every connection when given none
        return None
    for conn, _, raw in reader.messages(connections=conns):
        return reader.deserialize(raw, conn.msgtype)
    return None


def _plan(reader, bag: Path, topics: TopicMap, gt_offset: str) -> _Plan:
    if gt_offset not in GT_OFFSETS:
        raise InputError(f"unknown --gt-camera-offset {gt_offset!r} (choose from {', '.join(GT_OFFSETS)})")
    available = topics_of(reader)
    types = {t.topic: t.msgtype for t in available}
    have = describe_topics(available)
    notes: list[str] = []

    def resolve(role: str, topic: str, allowed: tuple[str, ...], required: bool) -> str | None:
        if topic not in types:
            if required or role in topics.explicit:
                raise InputError(f"{bag}: no {role.replace('_', ' ')} topic {topic!r} (set it with "
                                 f"--{role.replace('_', '-')}-topic); the bag has: {have}")
            notes.append(f"no {role.replace('_', ' ')} topic {topic} in the bag")
            return None
        if types[topic] not in allowed:
            raise InputError(f"{bag}: topic {topic} is {types[topic]}, expected {' or '.join(allowed)}")
        return topic

    roles = {"color": resolve("color", topics.color, (IMAGE, COMPRESSED), True),
             "camera_info": resolve("camera_info", topics.camera_info, (CAMERA_INFO,), True),
             "depth": resolve("depth", topics.depth, (IMAGE,), False),
             "depth_camera_info": resolve("depth_camera_info", topics.depth_camera_info, (CAMERA_INFO,), False)
             if topics.depth in types else None,
             "imu": resolve("imu", topics.imu, (IMU_TYPE,), False)}
    tf_topics = [t for t in topics.tf if t in types]
    for t in tf_topics:
        if types[t] not in TF_TYPES:
            raise InputError(f"{bag}: topic {t} is {types[t]}, expected {' or '.join(TF_TYPES)}")
    missing_tf = [t for t in topics.tf if t not in types]
    if "tf" in topics.explicit and missing_tf:
        raise InputError(f"{bag}: no tf topic {', '.join(missing_tf)}; the bag has: {have}")
    roles = {k: v for k, v in roles.items() if v is not None}
    for i, t in enumerate(tf_topics):
        roles[f"tf{i}"] = t

    first_color = _first(reader, roles["color"])
    if first_color is None:
        raise InputError(f"{bag}: colour topic {roles['color']} has no messages")
    first_info = _first(reader, roles["camera_info"])
    if first_info is None:
        raise InputError(f"{bag}: camera_info topic {roles['camera_info']} has no messages")
    color_info = intrinsics_of(first_info, f"{bag}: {roles['camera_info']}")
    depth_info = None
    if "depth_camera_info" in roles:
        msg = _first(reader, roles["depth_camera_info"])
        depth_info = intrinsics_of(msg, f"{bag}: {roles['depth_camera_info']}") if msg is not None else None
    if "depth" in roles and depth_info is None:
        notes.append("no depth camera_info: depth calibration = the colour camera_info (depth assumed registered)")
    camera_frame = strip_frame(topics.camera_frame or first_color.header.frame_id)

    tree = FixedTree()
    gt_count = 0
    gt_key = (strip_frame(topics.gt_parent), strip_frame(topics.gt_child))
    conns = [c for c in reader.connections if c.topic in tf_topics]
    for conn, _, raw in reader.messages(connections=conns) if conns else ():  # none given = every connection
        for tf in reader.deserialize(raw, conn.msgtype).transforms:
            key = (strip_frame(tf.header.frame_id), strip_frame(tf.child_frame_id))
            if key == gt_key:
                gt_count += 1
            else:
                tree.add(*key, transform_matrix(tf.transform))
    offset = None
    gt_name = f"{gt_key[0]} -> {gt_key[1]}"
    if gt_count == 0:
        if {"gt_parent", "gt_child"} & topics.explicit:
            edges = ", ".join(f"{p} -> {c}" for p, c in sorted(tree.edges)) or "none"
            raise InputError(f"{bag}: no ground-truth transform {gt_name} in {', '.join(tf_topics) or 'tf'}; "
                             f"transforms present: {edges}")
        notes.append(f"no ground truth: no {gt_name} transform in the bag")
    elif gt_offset == "none":
        offset = np.eye(4)
        notes.append(f"ground truth: {gt_name} stored as the camera pose unchanged (--gt-camera-offset none)")
    else:
        found = tree.lookup(gt_key[1], camera_frame)
        if found is not None:
            offset, path = found
            moving = [f"{p} -> {c}" for p, c in sorted(tree.moving) if p in path and c in path]
            notes.append(f"ground truth: {gt_name} times the fixed tf chain {' -> '.join(path)} (T_{gt_key[1]}_"
                         f"{camera_frame}: t = {np.round(offset[:3, 3], 6).tolist()}, R = "
                         f"{np.round(offset[:3, :3], 6).tolist()}), i.e. the pose of the optical frame {camera_frame}"
                         + (f"; edges {', '.join(moving)} change over the bag, their first value is used"
                            if moving else ""))
        elif gt_offset == "tf":
            raise InputError(f"{bag}: no tf path from {gt_key[1]} to the camera frame {camera_frame} "
                             f"(frames in tf: {', '.join(sorted(tree.frames())) or 'none'}); use --camera-frame or "
                             f"--gt-camera-offset none")
        else:
            offset = np.eye(4)
            notes.append(f"WARNING ground truth: no tf path from {gt_key[1]} to the camera frame {camera_frame}; "
                         f"{gt_name} stored unchanged, so its axes are those of {gt_key[1]}, maybe not OpenCV "
                         f"optical axes (set --camera-frame, or --gt-camera-offset tf to make this an error)")
    return _Plan(roles, types[roles["color"]], camera_frame, offset, gt_count, color_info, depth_info, notes)


class _Calibrations:
    """Calibration messages written just before the images that use them, only when they change."""

    def __init__(self, order: StampOrder) -> None:
        self.order = order
        self.last: dict[str, CameraIntrinsics] = {}

    def write(self, topic: str, frame_id: str, t: int, t_bag: int, intr: CameraIntrinsics) -> None:
        if self.last.get(topic) != intr:
            self.order.push(topic, calibration(t, frame_id, intr), t, t_bag)
            self.last[topic] = intr


def convert_rosbag(source: str | Path, output: str | Path, *, topics: TopicMap | None = None,
                   gt_camera_offset: str = "auto", force: bool = False, compression: str = "lz4",
                   verify: bool = True) -> ConversionReport:
    bag = Path(source)
    out = Path(output)
    topics = topics or TopicMap()
    report = ConversionReport(out)
    with open_bag(bag) as reader:
        plan = _plan(reader, bag, topics, gt_camera_offset)
        roles = plan.topics
        role_of = {topic: role for role, topic in roles.items()}
        conns = [c for c in reader.connections if c.topic in role_of]
        total = sum(int(c.msgcount) for c in conns)
        notes = list(plan.notes)
        notes.append("data time = header.stamp of each message (not the bag's record time); leading '/' removed "
                     "from frame ids")
        if plan.color_type == IMAGE:
            notes.append("colour: raw sensor_msgs/Image encoded as PNG (lossless)")
        else:
            notes.append("colour: sensor_msgs/CompressedImage bytes passed through")
        metadata = M.recording_metadata(**{
            M.SOURCE_FORMAT: "rosbag", M.DATASET: "ROS bag", M.SEQUENCE: bag.stem, M.SOURCE_NAME: bag.name,
            M.CONVERTER: "converters.rosbag", M.CONVERTER_VERSION: CONVERTER_VERSION,
            M.CONTRACT_VERSION: CONTRACT_VERSION, M.DEPTH_UNITS: M.DEPTH_UNITS_NONE, M.DEPTH_ENCODING: "",
            M.CAMERA_MODEL: f"camera_info {roles['camera_info']}", M.DISTORTION_MODEL: plan.color_info.distortion_model,
            M.TIME_SOURCE: M.TIME_SOURCE_RECORDED, M.HAS_GROUNDTRUTH: plan.gt_offset is not None,
            M.HAS_IMU: "imu" in roles})
        channel_meta = {T.COLOR_IMAGE: {"source_topic": roles["color"], "source_frame_id": plan.camera_frame,
                                        "encoding": "png (lossless, from raw Image)" if plan.color_type == IMAGE
                                        else "as recorded (CompressedImage passed through)"},
                        T.COLOR_CALIBRATION: {"source_topic": roles["camera_info"]}}
        if "depth" in roles:
            channel_meta[T.DEPTH_IMAGE] = {"source_topic": roles["depth"],
                                           "units": "by encoding: 32FC1 metres, 16UC1 millimetres (REP 118)"}
            channel_meta[T.DEPTH_CALIBRATION] = {"source_topic": roles.get("depth_camera_info", roles["camera_info"])}
        if "imu" in roles:
            channel_meta[T.IMU] = {"source_topic": roles["imu"], "units": "m/s^2, rad/s (ROS sensor_msgs/Imu)"}
        if plan.gt_offset is not None:
            gt = f"{strip_frame(topics.gt_parent)} -> {strip_frame(topics.gt_child)}"
            channel_meta[T.GT_POSE] = {"source": f"tf {gt}", "frame": plan.camera_frame}
            channel_meta[T.GT_TF] = {"source": f"tf {gt}", "frame": plan.camera_frame}
        color_stamps: list[int] = []
        depth_stamps: list[int] = []
        depth_encodings: set[str] = set()
        dropped: dict[str, int] = {}
        header_fallback = 0
        compressed_size: tuple[int, int] | None = None
        with McapWriter(out, metadata, force=force, compression=compression, channel_metadata=channel_meta,
                        inputs=input_files(bag)) as mcap:
            order = StampOrder(mcap.write)
            calibs = _Calibrations(order)
            color_info, depth_info = plan.color_info, plan.depth_info
            gt_key = (strip_frame(topics.gt_parent), strip_frame(topics.gt_child))
            for conn, t_bag, raw in progress(reader.messages(connections=conns), total=total, desc="rosbag"):
                role = role_of[conn.topic]
                msg = reader.deserialize(raw, conn.msgtype)
                where = f"{bag}: {conn.topic} at bag time {t_bag} ns"
                if role.startswith("tf"):
                    for tf in msg.transforms:
                        key = (strip_frame(tf.header.frame_id), strip_frame(tf.child_frame_id))
                        if key != gt_key or plan.gt_offset is None:
                            continue
                        t = stamp_of(tf.header) or t_bag
                        T_world_camera = transform_matrix(tf.transform) @ plan.gt_offset
                        order.push(T.GT_POSE, pose_in_frame(t, T.GT_WORLD_FRAME, T_world_camera), t, t_bag)
                        order.push(T.GT_TF, frame_transforms(t, T.GT_WORLD_FRAME, T.GT_CAMERA_FRAME, T_world_camera), t,
                                   t_bag)
                    continue
                t = stamp_of(msg.header)
                if t == 0:
                    t, header_fallback = t_bag, header_fallback + 1
                if role == "camera_info":
                    color_info = intrinsics_of(msg, where)
                elif role == "depth_camera_info":
                    depth_info = intrinsics_of(msg, where)
                elif role == "color":
                    if color_stamps and t <= color_stamps[-1]:
                        dropped["colour frames with a repeated or earlier stamp"] = \
                            dropped.get("colour frames with a repeated or earlier stamp", 0) + 1
                        continue
                    if conn.msgtype == IMAGE:
                        data, fmt, size = raw_color_to_png(msg, where), "png", (int(msg.width), int(msg.height))
                    else:
                        data, fmt = compressed_color(msg, where)
                        if compressed_size is None or verify:  # decoding every JPEG is what --no-verify skips
                            size = _compressed_size(data, where)
                            if compressed_size is not None and size != compressed_size:
                                raise InputError(f"{where}: image size changes mid-bag ({size} after "
                                                 f"{compressed_size})")
                            compressed_size = size
                    calibs.write(T.COLOR_CALIBRATION, T.CAMERA_FRAME, t, t_bag, _sized(color_info, *size))
                    order.push(T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, data, fmt), t, t_bag)
                    color_stamps.append(t)
                elif role == "depth":
                    depth, encoding = depth_array(msg, where)
                    intr = _sized(depth_info or color_info, depth.shape[1], depth.shape[0])
                    calibs.write(T.DEPTH_CALIBRATION, T.DEPTH_CAMERA_FRAME, t, t_bag, intr)
                    build = depth_image_metres if encoding == DEPTH_METRES else depth_image_millimetres
                    order.push(T.DEPTH_IMAGE, build(t, T.DEPTH_CAMERA_FRAME, depth), t, t_bag)
                    depth_stamps.append(t)
                    depth_encodings.add(encoding)
                elif role == "imu":
                    order.push(T.IMU, imu_message(_imu_sample(msg, t)), t, t_bag)
            order.flush()
            if not color_stamps:
                raise InputError(f"{bag}: no colour image could be converted from {roles['color']}")
            if len(depth_encodings) > 1:
                notes.append(f"depth encodings mixed in the bag: {', '.join(sorted(depth_encodings))}")
            if depth_encodings:
                first = sorted(depth_encodings)[0]
                mcap.metadata.update({M.DEPTH_UNITS: M.DEPTH_UNITS_METRES if first == DEPTH_METRES
                                      else M.DEPTH_UNITS_MILLIMETRES,
                                      M.DEPTH_ENCODING: first, M.DEPTH_INVALID: "0 or NaN"})
            if order.late:
                notes.append(f"{order.late} messages lag their bag time by over "
                             f"{DEFAULT_WINDOW_NS / 1e9:g} s: written out of stamp order")
            if header_fallback:
                notes.append(f"{header_fallback} messages had a zero header.stamp: their bag time was used")
            if plan.gt_offset is not None:
                notes.append(f"ground-truth camera frame: {plan.camera_frame}")
            pairs = len(associate(np.array(color_stamps, dtype=np.int64), np.array(depth_stamps, dtype=np.int64),
                                  PAIR_MAX_DT_NS)) if depth_stamps else 0
            report.frames, report.pairs, report.dropped = len(color_stamps), pairs, dropped
            report.duration_s = (color_stamps[-1] - color_stamps[0]) / 1e9
            report.notes = notes
            mcap.metadata.update({M.COLOR_FRAMES: str(len(color_stamps)), M.DEPTH_FRAMES: str(len(depth_stamps)),
                                  M.PAIRED_FRAMES: str(pairs), M.ASSOCIATION_MAX_DT_S: "0.02",
                                  M.NOTES: "; ".join(notes)})
    return report.finish()


def _compressed_size(data: bytes, where: str) -> tuple[int, int]:
    import cv2

    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{where}: CompressedImage does not decode")
    return img.shape[1], img.shape[0]


def _imu_sample(msg, t: int) -> ImuSample:
    a, w = msg.linear_acceleration, msg.angular_velocity
    cov = np.asarray(msg.angular_velocity_covariance).reshape(-1)
    no_gyro = cov.size > 0 and cov[0] == -1  # REP 145 / sensor_msgs: -1 means "not provided"
    return ImuSample(t, (float(a.x), float(a.y), float(a.z)), None if no_gyro else (float(w.x), float(w.y), float(w.z)))
