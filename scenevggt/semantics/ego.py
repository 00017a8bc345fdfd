"""Where an object is from the user: the camera of the block's last frame (paper, Ego-location)."""

from __future__ import annotations

import math

import numpy as np


def distance_and_bearing(T_world_camera: np.ndarray, position: np.ndarray) -> tuple[float, float]:
    """(Euclidean distance in m, bearing in degrees: 0 = straight ahead, positive = to the right).

    The bearing lives in the camera's x-z plane (OpenCV axes: x right, z forward), so it reads the way a
    person holding the camera turns; +-180 is behind.
    """
    p = np.asarray(position, dtype=np.float64)
    centre = T_world_camera[:3, 3]
    cam = T_world_camera[:3, :3].T @ (p - centre)
    return float(np.linalg.norm(p - centre)), float(math.degrees(math.atan2(cam[0], cam[2])))


def describe_direction(bearing_deg: float, ahead_deg: float = 10.0) -> str:
    """'straight ahead', 'ahead, 20 deg left', 'behind, 150 deg right' ..."""
    b = float(bearing_deg)
    if abs(b) < ahead_deg:
        return "straight ahead"
    side = "right" if b > 0 else "left"
    where = "ahead" if abs(b) <= 90 else "behind"
    return f"{where}, {abs(b):.0f} deg {side}"
