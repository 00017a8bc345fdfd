"""The world's up direction from the camera poses of a hand-held walk (when no gravity sensor is given).

Why not the mean of the cameras' -y axes: a person looking at chairs holds the camera pitched down, so
that mean tilts towards where they look (13 degrees on the built-in scene), and a tilted "up" shears the
seat column of the free-seat test off the seat. A hand-held camera pitches a lot but rolls little, so
its x axis stays horizontal: up is the direction orthogonal to every x axis. When the walk turned enough
for the x axes to span the horizontal plane, that is their covariance's least eigenvector; before that
(one heading only, where pitch cannot be told from the rotations) it is the mean -y axis.
"""

from __future__ import annotations

import numpy as np

#: the x axes span a plane once the second eigenvalue of their covariance is this share of the largest
#: (about 25 degrees of turning)
PLANE_SPREAD = 0.05
FALLBACK_UP = np.array([0.0, -1.0, 0.0])  # camera convention: y down


class WorldUp:
    """Running estimate: `add` each block's camera rotations, `up()` at any time (unit vector)."""

    def __init__(self) -> None:
        self.minus_y = np.zeros(3)
        self.xx = np.zeros((3, 3))

    def add(self, rotations: np.ndarray) -> None:
        """rotations: [N, 3, 3] world-from-camera rotations."""
        R = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
        if len(R) == 0:
            return
        x = R[:, :, 0]
        self.minus_y += -R[:, :, 1].sum(axis=0)
        self.xx += x.T @ x

    def up(self) -> np.ndarray:
        if np.linalg.norm(self.minus_y) == 0:
            return FALLBACK_UP.copy()
        guess = self.minus_y / np.linalg.norm(self.minus_y)
        w, v = np.linalg.eigh(self.xx)  # ascending
        if not (w[2] > 0 and w[1] >= PLANE_SPREAD * w[2]):
            return guess
        up = v[:, 0] / np.linalg.norm(v[:, 0])
        return up if float(up @ guess) >= 0 else -up
