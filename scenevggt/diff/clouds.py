"""Map point clouds: counts per block, and the symmetric Chamfer distance when asked (Open3D)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class CloudDiff:
    blocks_a: int
    blocks_b: int
    points_a: int
    points_b: int
    count_mismatch_blocks: int  # block times whose point counts differ (or exist on one side only)
    relative_count_diff: float  # |Na - Nb| / max(Na, 1)
    chamfer_m: float | None  # mean of the two mean nearest-neighbour distances


def chamfer_distance(a: np.ndarray, b: np.ndarray) -> float:
    import open3d as o3d

    if len(a) == 0 and len(b) == 0:
        return 0.0
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    pa = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(a, dtype=np.float64)))
    pb = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(b, dtype=np.float64)))
    d_ab = np.asarray(pa.compute_point_cloud_distance(pb))
    d_ba = np.asarray(pb.compute_point_cloud_distance(pa))
    return float((d_ab.mean() + d_ba.mean()) / 2.0)


def compare_clouds(counts_a: list[tuple[int, int]], counts_b: list[tuple[int, int]],
                   points_a: np.ndarray | None = None, points_b: np.ndarray | None = None) -> CloudDiff:
    ca, cb = dict(counts_a), dict(counts_b)
    mismatch = sum(1 for t in set(ca) | set(cb) if ca.get(t) != cb.get(t))
    na, nb = sum(ca.values()), sum(cb.values())
    chamfer = None
    if points_a is not None and points_b is not None:
        chamfer = chamfer_distance(points_a, points_b)
    return CloudDiff(len(ca), len(cb), na, nb, mismatch, abs(na - nb) / max(na, 1), chamfer)
