"""A scripted stand-in for the rgbd backend's tracker: known poses, keyframes and one graph optimisation, so the
backend's re-anchoring and revision logic can be checked against hand-computed poses."""

from __future__ import annotations

import numpy as np

from scenevggt.geometry.rgbd_tracker import TrackedFrame


def yaw_pose(x: float, yaw_deg: float = 0.0) -> np.ndarray:
    a = np.radians(yaw_deg)
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T[0, 3] = x
    return T


class ScriptedTracker:
    """Frame i is at yaw_pose(0.01 i, 2 i); frames 0-3 hang from keyframe 1 (the origin), frame 4 makes keyframe 2,
    and at frame 4 the graph's optimisation moves keyframe 1 by 5 cm."""

    def __init__(self, backend) -> None:
        self.graph = backend.tracker.graph
        self.n = 0

    def __call__(self, rgb, depth, K, t_colour_ns, t_depth_ns=None, readout_s=0.0) -> TrackedFrame:
        i, self.n = self.n, self.n + 1
        pose = yaw_pose(0.01 * i, 2.0 * i)
        if i == 4:
            self.graph.optimisations += 1
            self.graph.optimised = {1: yaw_pose(0.05), 2: pose}
        key = 1 if i < 4 else 2
        anchor = np.eye(4) if key == 1 else yaw_pose(0.04, 8.0)  # keyframe 2 is frame 4
        return TrackedFrame(pose, "tracked", 1.0, key, np.linalg.inv(anchor) @ pose)
