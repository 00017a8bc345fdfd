"""Which bag topics and tf frames feed which contract channels (defaults fit the TUM RGB-D bags).

Kept free of heavy imports: the CLI reads the defaults for its help text.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class TopicMap:
    """`explicit` names the fields the user set: those must exist in the bag (defaults may be absent)."""

    color: str = "/camera/rgb/image_color"
    depth: str = "/camera/depth/image"
    camera_info: str = "/camera/rgb/camera_info"
    depth_camera_info: str = "/camera/depth/camera_info"
    imu: str = "/imu"
    tf: tuple[str, ...] = ("/tf", "/tf_static")
    gt_parent: str = "world"  # TUM: mocap /world -> /kinect (the Kinect body, not its optical frame)
    gt_child: str = "kinect"
    camera_frame: str | None = None  # optical frame of the colour camera; default: the images' frame_id
    explicit: frozenset[str] = field(default_factory=frozenset)
