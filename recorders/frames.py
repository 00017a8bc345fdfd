"""What a source hands the recorder: one capture, stamped when it was captured (never when written)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from data_schemas.records import CameraIntrinsics


@dataclass
class CapturedFrame:
    """One colour image (and aligned depth) as it left the device.

    `depth` is either uint16 in `depth_units_m` per count (what RGB-D devices deliver; stored losslessly)
    or float32 metres. Invalid depth is 0 (or NaN for float32).
    """

    timestamp_ns: int
    rgb: np.ndarray  # uint8 HxWx3
    depth: np.ndarray | None = None
    depth_units_m: float = 0.001
    depth_timestamp_ns: int | None = None


@dataclass
class SourceInfo:
    """What the source knows about itself; written into the session's metadata."""

    kind: str  # "camera", "device", "stream", "video_file", "realsense", "synthetic"
    device: str  # human-readable name (camera index, device path, file name, model + serial)
    width: int
    height: int
    fps: float  # nominal rate (0 = unknown)
    clock: str  # "device", "monotonic", "file"
    live: bool  # True: frames arrive in real time, so a slow writer drops frames instead of waiting
    intrinsics: CameraIntrinsics | None = None  # from the device, when it reports them
    depth_registered: bool = False  # depth is aligned to the colour image's pixel grid
    extra: dict[str, str] = field(default_factory=dict)
