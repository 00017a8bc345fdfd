"""What a Foxglove / Lichtblick user needs beside the data: a z-up frame tree, trajectories, a map after a seek.

Why: the pipeline's world has OpenCV axes (y down, z forward), while a 3D viewer's up is +z, and an
arrow is a pose's +x axis (an optical frame's right). So the replay adds, without touching the data
channels:
- `map`, a root with z up, above `world` through one fixed transform chosen from the first camera's
  pose (its y axis is taken as down, its view direction projected on the floor as map +x; the world
  origin, the first camera, stays at the map origin);
- `camera_link`, a body frame with x forward, y left, z up (as ROS `camera_link`), under the optical
  `camera`;
- the path so far of each pose channel (PosesInFrame of the body frame, subsampled to a bound);
- the accumulated map (bounded), because each map message holds only one block's new points.
"""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame

from . import topics as T
from .messages import frame_transforms, point_cloud
from .transforms import matrix_to_quat

# camera_link (x forward, y left, z up) in the optical frame (x right, y down, z forward)
T_OPTICAL_BODY = np.array([[0.0, -1.0, 0.0, 0.0],
                           [0.0, 0.0, -1.0, 0.0],
                           [1.0, 0.0, 0.0, 0.0],
                           [0.0, 0.0, 0.0, 1.0]])

MAX_TRAJECTORY_POSES = 2000  # a trajectory message holds at most this many poses (evenly subsampled)
MAP_EVERY_BLOCKS = 10  # the accumulated map is published every this many blocks, and after the last
MAX_MAP_POINTS = 200_000  # and holds at most this many points (every k-th point once it grows past)


def map_from_world(T_world_camera0: np.ndarray) -> np.ndarray:
    """T_map_world: z up along the first camera's -y, x along its view direction on the floor."""
    R = np.asarray(T_world_camera0, dtype=np.float64)[:3, :3]
    up = -R[:, 1]
    forward = R[:, 2] - (R[:, 2] @ up) * up
    if np.linalg.norm(forward) < 1e-6:  # looking straight down or up: use its x axis instead
        forward = np.cross(-R[:, 0], up)
    x = forward / np.linalg.norm(forward)
    z = up / np.linalg.norm(up)
    y = np.cross(z, x)
    out = np.eye(4)
    out[:3, :3] = np.stack([x, y, z])  # rows: the map axes in world coordinates
    return out


def static_transforms(timestamp_ns: int, T_map_world: np.ndarray) -> FrameTransforms:
    """map -> world and camera -> camera_link, the tree's fixed edges (written once)."""
    msg = frame_transforms(timestamp_ns, T.MAP_FRAME, T.WORLD_FRAME, T_map_world)
    msg.transforms.extend(frame_transforms(timestamp_ns, T.CAMERA_FRAME, T.CAMERA_BODY_FRAME,
                                           T_OPTICAL_BODY).transforms)
    return msg


def groundtruth_transform(timestamp_ns: int, T_world_gtworld: np.ndarray) -> FrameTransforms:
    """world -> gt_world: the ground truth's world placed in ours (the inverse of eval's SE3 fit)."""
    return frame_transforms(timestamp_ns, T.WORLD_FRAME, T.GT_WORLD_FRAME, T_world_gtworld)


def _subsample(n: int, limit: int) -> np.ndarray:
    """Indices of at most `limit` of n items, evenly spread, always with the first and the last."""
    if n <= limit:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, limit)).astype(np.int64))


class TrajectoryEncoder:
    """The path so far of one pose channel, as PosesInFrame of the body frame (arrows point forward).

    Each pose is converted once, when added (position and quaternion as floats): every block republishes
    the path, so converting there would cost a session of N frames N^2 / block conversions.
    """

    def __init__(self, frame_id: str, max_poses: int = MAX_TRAJECTORY_POSES) -> None:
        self.frame_id = frame_id
        self.max_poses = max_poses
        self.poses: list[tuple[float, ...]] = []  # x, y, z, qx, qy, qz, qw of the body frame

    def add(self, T_frame_camera: np.ndarray) -> None:
        Tm = np.asarray(T_frame_camera, dtype=np.float64) @ T_OPTICAL_BODY
        self.poses.append((*(float(v) for v in Tm[:3, 3]), *(float(v) for v in matrix_to_quat(Tm[:3, :3]))))

    def message(self, timestamp_ns: int) -> PosesInFrame:
        msg = PosesInFrame(frame_id=self.frame_id)
        msg.timestamp.FromNanoseconds(int(timestamp_ns))
        for k in _subsample(len(self.poses), self.max_poses):
            x, y, z, qx, qy, qz, qw = self.poses[k]
            pose = msg.poses.add()
            pose.position.x, pose.position.y, pose.position.z = x, y, z
            pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = qx, qy, qz, qw
        return msg


class MapAccumulator:
    """Every block's new points, kept to at most `max_points` by dropping every other point when full.

    The thinning is deterministic (fixed strides), so the same run gives the same bytes."""

    def __init__(self, max_points: int = MAX_MAP_POINTS, every_blocks: int = MAP_EVERY_BLOCKS) -> None:
        if max_points < 1 or every_blocks < 1:
            raise ValueError("max_points and every_blocks must be >= 1")
        self.max_points = max_points
        self.every_blocks = every_blocks
        self.points = np.zeros((0, 3), dtype=np.float32)
        self.colors = np.zeros((0, 3), dtype=np.uint8)
        self.stride = 1  # a new block keeps every stride-th point, as the older ones were thinned
        self.blocks = 0
        self.published_at_block = 0

    def add(self, points: np.ndarray, colors: np.ndarray | None) -> None:
        pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        cols = (np.full((len(pts), 3), 255, np.uint8) if colors is None
                else np.asarray(colors, dtype=np.uint8).reshape(-1, 3))
        self.points = np.concatenate([self.points, pts[::self.stride]])
        self.colors = np.concatenate([self.colors, cols[::self.stride]])
        while len(self.points) > self.max_points:
            self.points, self.colors = self.points[::2], self.colors[::2]
            self.stride *= 2
        self.blocks += 1

    @property
    def due(self) -> bool:
        """True every `every_blocks` blocks."""
        return self.blocks % self.every_blocks == 0 and self.blocks != self.published_at_block

    @property
    def unpublished(self) -> bool:
        return self.blocks != self.published_at_block

    def message(self, timestamp_ns: int) -> PointCloud:
        self.published_at_block = self.blocks
        return point_cloud(int(timestamp_ns), T.WORLD_FRAME, self.points, self.colors)


__all__ = ["MapAccumulator", "TrajectoryEncoder", "T_OPTICAL_BODY", "groundtruth_transform",
           "map_from_world", "static_transforms"]
