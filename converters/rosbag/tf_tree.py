"""The fixed part of a bag's tf tree, to carry a ground-truth body pose over to the camera's optical frame.

TUM's bags publish the mocap pose as `/world -> /kinect` (the Kinect body) and the OpenNI frames
(`/kinect -> ... -> /openni_rgb_optical_frame`) in the same `/tf`. The contract's ground truth is the
camera's optical frame, so T_world_camera = T_world_kinect * T_kinect_optical, with the second factor
looked up here from the non-ground-truth edges (taken as fixed: their first value).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from data_schemas.transforms import pose_matrix


def strip_frame(frame_id: str) -> str:
    """ROS 1 allowed a leading '/'; tf2, ROS 2 and Foxglove do not."""
    return str(frame_id).lstrip("/")


def transform_matrix(tf) -> np.ndarray:
    """geometry_msgs/Transform -> 4x4 T_parent_child."""
    t, r = tf.translation, tf.rotation
    return pose_matrix(np.array([t.x, t.y, t.z]), np.array([r.x, r.y, r.z, r.w]))


@dataclass
class FixedTree:
    edges: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)  # (parent, child) -> T_parent_child
    moving: set[tuple[str, str]] = field(default_factory=set)  # edges whose value changed over the bag

    def add(self, parent: str, child: str, T_parent_child: np.ndarray) -> None:
        key = (parent, child)
        first = self.edges.get(key)
        if first is None:
            self.edges[key] = T_parent_child
        elif (np.abs(first[:3, 3] - T_parent_child[:3, 3]).max() > 1e-3
              or np.abs(first[:3, :3] - T_parent_child[:3, :3]).max() > 1e-3):
            self.moving.add(key)

    def frames(self) -> set[str]:
        return {f for key in self.edges for f in key}

    def lookup(self, source: str, target: str) -> tuple[np.ndarray, list[str]] | None:
        """T_source_target along the tree (edges walked either way), and the path; None if unconnected."""
        if source == target:
            return np.eye(4), [source]
        neighbours: dict[str, list[tuple[str, np.ndarray]]] = {}
        for (parent, child), T in self.edges.items():
            neighbours.setdefault(parent, []).append((child, T))
            neighbours.setdefault(child, []).append((parent, np.linalg.inv(T)))
        queue = deque([(source, np.eye(4), [source])])
        seen = {source}
        while queue:
            frame, T_source_frame, path = queue.popleft()
            for nxt, T_frame_next in sorted(neighbours.get(frame, []), key=lambda e: e[0]):
                if nxt in seen:
                    continue
                T_next = T_source_frame @ T_frame_next
                if nxt == target:
                    return T_next, path + [nxt]
                seen.add(nxt)
                queue.append((nxt, T_next, path + [nxt]))
        return None
