"""Plain dataclasses for data that crosses module lines (in memory, our conventions).

Poses are 4x4 camera-to-world `T_world_camera` (metres, OpenCV axes); times are integer nanoseconds;
images are uint8 RGB HxWx3; depth is float32 metres (NaN or 0 = invalid); instance ids uint16 (0 = none).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np


def vec3(values: Any) -> tuple[float, float, float]:
    """Three numbers (a list, tuple or numpy array) as the plain float triple the records hold.

    Raises TypeError / ValueError for anything that is not exactly three numbers."""
    x, y, z = values
    return float(x), float(y), float(z)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics for the image size actually stored."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: str = "plumb_bob"
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, width: int, height: int) -> "CameraIntrinsics":
        """The same camera resampled to another image size (pixel-edge convention)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5,
            self.distortion_model, self.distortion,
        )

    @staticmethod
    def from_K(K: np.ndarray, width: int, height: int) -> "CameraIntrinsics":
        return CameraIntrinsics(int(width), int(height), float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))


@dataclass
class Frame:
    """One colour frame with what was recorded at (about) the same time."""

    index: int
    timestamp_ns: int
    rgb: np.ndarray  # uint8 HxWx3
    intrinsics: CameraIntrinsics
    depth: np.ndarray | None = None  # float32 metres, at depth_intrinsics' size, NaN/0 invalid
    depth_intrinsics: CameraIntrinsics | None = None
    depth_timestamp_ns: int | None = None
    depth_confidence: np.ndarray | None = None  # uint8, same size as depth
    gt_T_world_camera: np.ndarray | None = None  # 4x4 float64
    instance_ids: np.ndarray | None = None  # uint16 HxW, 0 = none
    instance_classes: dict[int, str] | None = None
    # the segmenter's confidence (0..1) per instance id, when the recording carries it (None: it does not;
    # an id missing from the dict has no score either)
    instance_scores: dict[int, float] | None = None
    color_readout_s: float = 0.0  # rolling-shutter readout of the colour camera, first row to last (0: global)


@dataclass(frozen=True)
class ImuSample:
    timestamp_ns: int
    linear_acceleration: tuple[float, float, float]  # m/s^2
    angular_velocity: tuple[float, float, float] | None = None  # rad/s


# an object's state (paper, Change detection): seen in the last block, kept while unseen, or gone.
# Written once here; the memory and the message schema read these names.
ObjectStateName = Literal["RECENT", "RETAINED", "REMOVED"]
OBJECT_STATE_NAMES = get_args(ObjectStateName)
RECENT, RETAINED, REMOVED = OBJECT_STATE_NAMES


@dataclass
class ObjectState:
    """An object of the memory as of one block (also the synthetic scene's ground truth)."""

    object_id: int
    class_name: str
    state: ObjectStateName
    confidence: float
    position: tuple[float, float, float]
    box_min: tuple[float, float, float]
    box_max: tuple[float, float, float]
    first_seen_ns: int
    last_seen_ns: int
    distance_m: float | None = None
    bearing_deg: float | None = None  # positive = to the user's right


EVENT_KINDS = ("appeared", "left_view", "reappeared", "removed", "moved")


@dataclass
class ChangeEvent:
    timestamp_ns: int
    object_id: int
    class_name: str
    kind: str  # one of EVENT_KINDS
    position: tuple[float, float, float] | None = None
    detail: str = ""
    from_position: tuple[float, float, float] | None = None  # "moved": where the object was (position: where it is)


SEAT_STATUSES = ("free", "occupied", "unknown")


@dataclass
class SeatAnswer:
    seat_id: int
    class_name: str
    status: str  # one of SEAT_STATUSES
    position: tuple[float, float, float]
    distance_m: float | None = None
    bearing_deg: float | None = None
    occupant_ids: list[int] = field(default_factory=list)
