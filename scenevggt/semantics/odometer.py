"""How far the camera has travelled and turned since a time: the drift a remembered object's place may carry.

Why: a tracker's pose error relative to an earlier sighting grows with the camera's motion since then
(odometry drift accumulates per metre walked and per degree turned; a loop closure later corrects it, but
re-identification happens before). So the re-identification gate of an object last seen 10 m and 360
degrees of turning ago must be wider than that of an object seen a second ago, and wider for a far object
(a rotation error moves it by distance x angle). `drift_m` turns the travelled path into that widening,
with rates that describe the tracker (ReidParams.drift_per_m, drift_deg_per_deg).
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np

from data_schemas.transforms import relative_rotation_angles_deg


class Odometer:
    """Cumulative path length (m) and turning (deg) of the camera at each frame time (bounded by `forget`)."""

    def __init__(self) -> None:
        self.ts: list[int] = []
        self.path_m: list[float] = []
        self.turn_deg: list[float] = []
        self._last: np.ndarray | None = None

    def add(self, timestamps_ns: list[int], T_world_camera: np.ndarray) -> None:
        """Append frames newer than the last one added (a list's keyframes repeat earlier frames)."""
        for t, T in zip(timestamps_ns, T_world_camera):
            if self.ts and int(t) <= self.ts[-1]:
                continue
            if self._last is None:
                step_m = step_deg = 0.0
            else:
                step_m = float(np.linalg.norm(T[:3, 3] - self._last[:3, 3]))
                step_deg = float(relative_rotation_angles_deg(self._last[None, :3, :3], T[None, :3, :3])[0])
            self.ts.append(int(t))
            self.path_m.append((self.path_m[-1] if self.path_m else 0.0) + step_m)
            self.turn_deg.append((self.turn_deg[-1] if self.turn_deg else 0.0) + step_deg)
            self._last = np.asarray(T, np.float64)

    def since(self, t_ns: int) -> tuple[float, float]:
        """(metres travelled, degrees turned) from the last frame at or before `t_ns` to the newest frame."""
        if not self.ts:
            return 0.0, 0.0
        k = max(0, bisect_right(self.ts, int(t_ns)) - 1)
        return self.path_m[-1] - self.path_m[k], self.turn_deg[-1] - self.turn_deg[k]

    def forget(self, before_ns: int) -> None:
        """Drop frames older than the last one at or before `before_ns` (no object was seen earlier)."""
        k = max(0, bisect_right(self.ts, int(before_ns)) - 1)
        if k > 0:
            del self.ts[:k], self.path_m[:k], self.turn_deg[:k]


def drift_m(path_m: float, turn_deg: float, distance_m: float, per_m: float, deg_per_deg: float) -> float:
    """How far drift may have moved a remembered point at `distance_m` from the camera: `per_m` of the path
    plus the arc of `deg_per_deg` of the turning at that distance."""
    return per_m * path_m + distance_m * float(np.tan(np.radians(min(deg_per_deg * turn_deg, 45.0))))
