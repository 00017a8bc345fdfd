"""Should an object be seen from a camera? Projection, image bounds, front side, depth test (paper, Change detection)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_schemas import camera
from data_schemas.records import CameraIntrinsics


@dataclass
class Visibility:
    total: int  # object points tested
    in_view: int  # |Omega|: in front of the camera and inside the image
    visible: int  # of those, z_proj <= z_obs + delta
    visible_u: np.ndarray  # int pixel columns of the visible points
    visible_v: np.ndarray  # int pixel rows
    image_pixels: int = 0  # width x height of the camera tested
    median_depth: float = float("nan")  # camera depth of the in-view points (the pixel tolerance follows it)

    @property
    def f_vis(self) -> float:
        return self.visible / self.in_view if self.in_view else 0.0

    @property
    def visible_pixels(self) -> int:
        """Distinct pixels the visible points land on: the visible projected area (a lower bound)."""
        if len(self.visible_u) == 0:
            return 0
        return int(len(np.unique(self.visible_v.astype(np.int64) * 1_000_003 + self.visible_u)))

    @property
    def area_fraction(self) -> float:
        """Visible projected area as a fraction of the image (slivers at the border score low)."""
        return self.visible_pixels / self.image_pixels if self.image_pixels else 0.0


def object_visibility(points: np.ndarray, T_world_camera: np.ndarray, intrinsics: CameraIntrinsics,
                      depth: np.ndarray, delta: float, delta_per_m: float = 0.0) -> Visibility:
    """Project world points into one camera and test them against its observed depth (NaN = no observation).

    The depth tolerance is `delta + delta_per_m * z`: depth noise and the depth error a pose error causes
    both grow with distance, so a fixed millimetre calls a far object occluded by its own surface."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Visibility(0, 0, 0, empty, empty, int(depth.shape[0] * depth.shape[1]))
    # NaN observed depth: cannot confirm, not visible
    p = camera.project(pts, intrinsics, T_world_camera, depth, camera.DepthTest.NOT_BEHIND,
                       camera.DepthTolerance(delta, delta_per_m), camera.InvalidDepth.HIDDEN)
    h, w = depth.shape[:2]
    z = p.z[p.inside]
    median_z = float(np.median(z)) if len(z) else float("nan")
    return Visibility(len(pts), int(p.inside.sum()), int(p.visible.sum()), p.ui[p.visible], p.vi[p.visible],
                      int(h * w), median_z)
