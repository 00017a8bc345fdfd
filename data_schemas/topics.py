"""Every topic name of the MCAP contract, and which schema each one carries.

Nothing else in the project spells a topic string: import the constants from here.
"""

from __future__ import annotations

from dataclasses import dataclass

# --- input side (converters, recorders, synthetic scene) -------------------------------------------
COLOR_IMAGE = "/camera/rgb/image"
COLOR_CALIBRATION = "/camera/rgb/calibration"
DEPTH_IMAGE = "/camera/depth/image"
DEPTH_CALIBRATION = "/camera/depth/calibration"
DEPTH_CONFIDENCE = "/camera/depth/confidence"
IMU = "/imu"
GT_POSE = "/groundtruth/pose"
GT_TF = "/groundtruth/tf"
INSTANCE_IMAGE = "/camera/instances/image"
INSTANCE_CLASSES = "/camera/instances/classes"
GT_OBJECTS = "/groundtruth/objects"
GT_EVENTS = "/groundtruth/events"
GT_SEATS = "/groundtruth/seats"

# --- output side (replay) ---------------------------------------------------------------------------
POSE_RAW = "/scenevggt/pose/raw"
POSE_SMOOTHED = "/scenevggt/pose/smoothed"
# per frame, written after the last block: the raw pose as the backend's last state has it (a pose graph's
# later loop closures moved the keyframe it hangs from); what a TUM-style evaluation of the whole run compares
POSE_FINAL = "/scenevggt/pose/final"
TF = "/tf"
OUT_INSTANCE_IMAGE = "/scenevggt/instances/image"
MAP_POINTS = "/scenevggt/map/points"
OBJECTS_SCENE = "/scenevggt/objects/scene"
OBJECT_STATES = "/scenevggt/objects/states"
CHANGE_EVENTS = "/scenevggt/events"
SEATS = "/scenevggt/seats"
DIAGNOSTICS = "/scenevggt/diagnostics"
# for viewers (Foxglove / Lichtblick), beside the data above; README "Foxglove" says how they fit together
TF_STATIC = "/scenevggt/tf_static"  # once, at the first frame: map -> world (z up), camera -> camera_link
TF_GROUNDTRUTH = "/scenevggt/tf_groundtruth"  # once, at the first frame time: world -> gt_world (SE3 fit)
TRAJECTORY_RAW = "/scenevggt/trajectory/raw"  # the path so far, per block
TRAJECTORY_SMOOTHED = "/scenevggt/trajectory/smoothed"
TRAJECTORY_GT = "/scenevggt/trajectory/groundtruth"
TRAJECTORY_FINAL = "/scenevggt/trajectory/final"  # once, after the last block: the whole final path
POSE_ERROR = "/scenevggt/pose/error"  # per frame, raw pose vs ground truth after the SE3 fit
MAP_ACCUMULATED = "/scenevggt/map/accumulated"  # the whole map so far, bounded, every N blocks and at the end

# --- frame ids (Foxglove transform tree) -------------------------------------------------------------
# map (z up) -> world (the pipeline's OpenCV world) -> camera (optical: x right, y down, z forward)
#                                                       -> camera_link (body: x forward, y left, z up)
#                 world -> gt_world (ground truth's world) -> camera_gt
MAP_FRAME = "map"
WORLD_FRAME = "world"
CAMERA_FRAME = "camera"
CAMERA_BODY_FRAME = "camera_link"
GT_WORLD_FRAME = "gt_world"
DEPTH_CAMERA_FRAME = "depth_camera"
GT_CAMERA_FRAME = "camera_gt"

# --- metadata record names -----------------------------------------------------------------------------
RECORDING_METADATA = "recording"
REPLAY_METADATA = "replay"
SYNTHETIC_METADATA = "synthetic"  # the synthetic scene's generation parameters (seed, frames, sizes, version)
RECORDER_METADATA = "recorder"  # recorders: device, resolution, fps, calibration source (written first)
RECORDER_STATS_METADATA = "recorder_stats"  # recorders: frames written / dropped (written on clean finish)
LIVE_METADATA = "live"  # live mode: the frames the pipeline skipped, so a replay can reproduce the run
RECOVERY_METADATA = "recovery"  # `scenevggt recover`: what was kept and lost


@dataclass(frozen=True)
class TopicSpec:
    topic: str
    schema: str  # protobuf full name (foxglove.*) or our JSON schema name (scenevggt.*)
    encoding: str  # "protobuf" or "json"
    deterministic: bool = True  # diff ignores channels that are not


_PB = "protobuf"
_JSON = "json"

TOPICS: dict[str, TopicSpec] = {
    spec.topic: spec
    for spec in [
        TopicSpec(COLOR_IMAGE, "foxglove.CompressedImage", _PB),
        TopicSpec(COLOR_CALIBRATION, "foxglove.CameraCalibration", _PB),
        TopicSpec(DEPTH_IMAGE, "foxglove.RawImage", _PB),
        TopicSpec(DEPTH_CALIBRATION, "foxglove.CameraCalibration", _PB),
        TopicSpec(DEPTH_CONFIDENCE, "foxglove.RawImage", _PB),
        TopicSpec(IMU, "scenevggt.Imu", _JSON),
        TopicSpec(GT_POSE, "foxglove.PoseInFrame", _PB),
        TopicSpec(GT_TF, "foxglove.FrameTransforms", _PB),
        TopicSpec(INSTANCE_IMAGE, "foxglove.RawImage", _PB),
        TopicSpec(INSTANCE_CLASSES, "scenevggt.InstanceClasses", _JSON),
        TopicSpec(GT_OBJECTS, "scenevggt.ObjectStates", _JSON),
        TopicSpec(GT_EVENTS, "scenevggt.ChangeEvents", _JSON),
        TopicSpec(GT_SEATS, "scenevggt.SeatAnswers", _JSON),
        TopicSpec(POSE_RAW, "foxglove.PoseInFrame", _PB),
        TopicSpec(POSE_SMOOTHED, "foxglove.PoseInFrame", _PB),
        TopicSpec(POSE_FINAL, "foxglove.PoseInFrame", _PB),
        TopicSpec(TF, "foxglove.FrameTransforms", _PB),
        TopicSpec(OUT_INSTANCE_IMAGE, "foxglove.RawImage", _PB),
        TopicSpec(MAP_POINTS, "foxglove.PointCloud", _PB),
        TopicSpec(OBJECTS_SCENE, "foxglove.SceneUpdate", _PB),
        TopicSpec(OBJECT_STATES, "scenevggt.ObjectStates", _JSON),
        TopicSpec(CHANGE_EVENTS, "scenevggt.ChangeEvents", _JSON),
        TopicSpec(SEATS, "scenevggt.SeatAnswers", _JSON),
        TopicSpec(DIAGNOSTICS, "scenevggt.Diagnostics", _JSON, deterministic=False),
        TopicSpec(TF_STATIC, "foxglove.FrameTransforms", _PB),
        TopicSpec(TF_GROUNDTRUTH, "foxglove.FrameTransforms", _PB),
        TopicSpec(TRAJECTORY_RAW, "foxglove.PosesInFrame", _PB),
        TopicSpec(TRAJECTORY_SMOOTHED, "foxglove.PosesInFrame", _PB),
        TopicSpec(TRAJECTORY_GT, "foxglove.PosesInFrame", _PB),
        TopicSpec(TRAJECTORY_FINAL, "foxglove.PosesInFrame", _PB),
        TopicSpec(POSE_ERROR, "scenevggt.PoseError", _JSON),
        TopicSpec(MAP_ACCUMULATED, "foxglove.PointCloud", _PB),
    ]
}


def spec_for(topic: str) -> TopicSpec:
    try:
        return TOPICS[topic]
    except KeyError:
        raise KeyError(f"topic {topic!r} is not part of the MCAP contract (data_schemas.topics)") from None
