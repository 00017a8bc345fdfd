"""Constant-velocity camera motion: the rotation prior for tracking and the depth-to-colour time shift.

A velocity is the body-frame twist between two poses divided by their time gap (rotation vector per
second, translation per second); `motion_over` turns it back into the relative pose over any interval,
so frame gaps of unequal length (dropped frames, colour-only frames) and sub-frame offsets (depth
captured a few ms off colour) use the same model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Velocity:
    """Body-frame angular (rad/s) and linear (m/s) velocity of a camera."""

    angular: np.ndarray  # (3,)
    linear: np.ndarray  # (3,)

    @staticmethod
    def zero() -> "Velocity":
        return Velocity(np.zeros(3), np.zeros(3))

    @staticmethod
    def between(T_a: np.ndarray, T_b: np.ndarray, dt_s: float) -> "Velocity":
        """The velocity that moves pose T_a (world<-camera) to T_b in dt_s seconds."""
        from scipy.spatial.transform import Rotation

        if dt_s <= 0:
            return Velocity.zero()
        rel = np.linalg.inv(T_a) @ T_b
        return Velocity(Rotation.from_matrix(rel[:3, :3]).as_rotvec() / dt_s, rel[:3, 3] / dt_s)

    def motion_over(self, dt_s: float) -> np.ndarray:
        """Relative pose T_a_b (camera at time t+dt_s in the camera at t), 4x4; negative dt_s goes back."""
        from scipy.spatial.transform import Rotation

        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(self.angular * dt_s).as_matrix()
        T[:3, 3] = self.linear * dt_s
        return T
