"""The real fr1/rpy frames of `../shared/fixtures/tum_fr1_rpy_first90`, read straight from the TUM lists (no
converter): each colour frame with its nearest depth at the tracker's 320 px, and its motion-capture pose."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from converters.tum.cameras import COLOR_CAMERAS
from data_schemas.records import CameraIntrinsics
from scenevggt.geometry.rgbd_odometry import downsample

#: TUM's fr1 colour camera as a pinhole: the frames here are not undistorted.
TUM_FR1: CameraIntrinsics = dataclasses.replace(COLOR_CAMERAS["fr1"], distortion=(0.0,) * 5)


def rpy_frames(fixtures_dir: Path, step: int = 1, stop: int | None = None,
               width: int = 320) -> list[tuple[tuple, np.ndarray]]:
    """Every `step`-th colour frame up to `stop`: ((rgb, depth, K) at `width`, true T_world_camera)."""
    folder = fixtures_dir / "tum_fr1_rpy_first90"

    def rows(name: str) -> list[list[str]]:
        return [line.split() for line in (folder / name).read_text().splitlines() if not line.startswith("#")]

    depths = [(float(t), p) for t, p in rows("depth.txt")]
    truth = np.array([[float(x) for x in row] for row in rows("groundtruth.txt")])
    out = []
    for t, path in [(float(t), p) for t, p in rows("rgb.txt")][:stop:step]:
        _, depth_path = min(depths, key=lambda d: abs(d[0] - t))
        rgb = cv2.cvtColor(cv2.imread(str(folder / path)), cv2.COLOR_BGR2RGB)
        raw = cv2.imread(str(folder / depth_path), cv2.IMREAD_UNCHANGED).astype(np.float32) / 5000.0
        depth = np.where(raw > 0, raw, np.nan).astype(np.float32)
        row = truth[np.argmin(np.abs(truth[:, 0] - t))]  # 100 Hz motion capture: within 5 ms
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(row[4:8]).as_matrix()
        T[:3, 3] = row[1:4]
        out.append((downsample(rgb, depth, TUM_FR1, width), T))
    return out
