"""Reconstruction accuracy / completion / Chamfer, as VGGT-SLAM evaluates 7-Scenes.

GT cloud: every input frame's depth (invalid and > max_depth dropped) back-projected with its
calibration and moved by its ground-truth pose. Estimate: the replay's map points. The estimate is
first moved by the trajectory's Sim(3) (Umeyama, from ATE), then refined by point-to-point ICP on
voxel-downsampled copies (5 cm, max correspondence 0.1 m). Nearest-neighbour distances both ways,
clipped at 0.5 m: accuracy = RMSE(est -> GT), completion = RMSE(GT -> est), Chamfer = their mean.
Host memory stays bounded: the GT cloud is voxel-downsampled as it grows (`gt_voxel_m`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from data_schemas import camera
from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.messages import decode_point_cloud
from data_schemas.reader import McapFile
from scenevggt.errors import InputError

from .alignment import Alignment

CLIP_M = 0.5
ICP_VOXEL_M = 0.05
ICP_MAX_CORRESPONDENCE_M = 0.1
MAX_DEPTH_M = 4.5


@dataclass
class ReconResult:
    accuracy_m: float
    completion_m: float
    chamfer_m: float
    est_points: int
    gt_points: int
    icp_fitness: float
    icp_transform: np.ndarray  # applied after the trajectory alignment


def _cloud(points: np.ndarray):
    import open3d as o3d

    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))


def gt_cloud_from_recording(path: str | os.PathLike, *, stride: int = 2, gt_voxel_m: float = 0.01,
                            max_depth_m: float = MAX_DEPTH_M) -> np.ndarray:
    source = FrameSource(path, load_instances=False, undistort=True)
    pieces, total = [], 0
    for frame in source:
        if frame.depth is None or frame.gt_T_world_camera is None:
            continue
        intr = frame.depth_intrinsics or frame.intrinsics
        u, v, z = camera.depth_pixels(frame.depth, stride=stride, max_depth=max_depth_m)
        pieces.append(camera.unproject(u, v, z, intr, frame.gt_T_world_camera))
        total += len(z)
        if total > 2_000_000:  # keep memory bounded: merge and thin
            pieces = [np.asarray(_cloud(np.concatenate(pieces)).voxel_down_sample(gt_voxel_m).points)]
            total = len(pieces[0])
    if not pieces:
        raise InputError(f"{path}: no frames with both depth and ground-truth pose for the reconstruction GT")
    merged = _cloud(np.concatenate(pieces))
    return np.asarray(merged.voxel_down_sample(gt_voxel_m).points) if gt_voxel_m > 0 else np.asarray(merged.points)


def map_points_from_output(path: str | os.PathLike) -> np.ndarray:
    file = McapFile(path)
    if T.MAP_POINTS not in file.topics():
        raise InputError(f"{file.path}: no map channel {T.MAP_POINTS} to evaluate the reconstruction")
    parts = [decode_point_cloud(m.message)[0] for m in file.messages([T.MAP_POINTS])]
    points = np.concatenate(parts) if parts else np.zeros((0, 3), np.float32)
    if len(points) == 0:
        raise InputError(f"{file.path}: the map channel has no points")
    return points.astype(np.float64)


def clipped_rmse(distances: np.ndarray, clip: float = CLIP_M) -> float:
    d = np.minimum(np.asarray(distances, dtype=np.float64), clip)
    return float(np.sqrt(np.mean(d * d)))


def evaluate_reconstruction(est_points: np.ndarray, gt_points: np.ndarray, trajectory_alignment: Alignment,
                            *, icp: bool = True) -> ReconResult:
    import open3d as o3d

    est = _cloud(trajectory_alignment.apply(est_points))
    gt = _cloud(gt_points)
    transform = np.eye(4)
    fitness = float("nan")
    if icp:
        reg = o3d.pipelines.registration.registration_icp(
            est.voxel_down_sample(ICP_VOXEL_M), gt.voxel_down_sample(ICP_VOXEL_M), ICP_MAX_CORRESPONDENCE_M,
            np.eye(4), o3d.pipelines.registration.TransformationEstimationPointToPoint())
        transform, fitness = np.asarray(reg.transformation), float(reg.fitness)
        est.transform(transform)
    acc = clipped_rmse(np.asarray(est.compute_point_cloud_distance(gt)))
    comp = clipped_rmse(np.asarray(gt.compute_point_cloud_distance(est)))
    return ReconResult(acc, comp, (acc + comp) / 2.0, len(est.points), len(gt.points), fitness, transform)
