"""The global map: one point per occupied voxel of a world-aligned grid (Open3D hash map).

Memory is bounded by the scene's extent at the voxel size, not by the number of frames: a revisited
voxel adds nothing. Each block's newly occupied voxels are what the output channel receives.
"""

from __future__ import annotations

import numpy as np

from .determinism import open3d_single_thread


class VoxelMap:
    def __init__(self, voxel_size: float, initial_capacity: int = 1 << 16) -> None:
        import open3d.core as o3c

        self.voxel_size = float(voxel_size)
        self._map = o3c.HashMap(initial_capacity, o3c.int64, (3,), [o3c.float32, o3c.uint8], [(3,), (3,)])

    def __len__(self) -> int:
        return int(self._map.size())

    def insert(self, points: np.ndarray, colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add points; returns the (voxel-mean) points and colours of voxels that were empty before."""
        import open3d.core as o3c
        import open3d as o3d

        if len(points) == 0:
            return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8)
        cloud = o3d.t.geometry.PointCloud(o3c.Tensor(np.ascontiguousarray(points, np.float32)))
        cloud.point.colors = o3c.Tensor(np.ascontiguousarray(colors, np.float32) / np.float32(255.0))
        with open3d_single_thread():  # the per-voxel means must not depend on thread timing
            down = cloud.voxel_down_sample(self.voxel_size)  # world-aligned grid, mean per voxel
        p = down.point.positions.numpy()
        c = np.clip(np.round(down.point.colors.numpy() * 255.0), 0, 255).astype(np.uint8)
        keys = np.floor(p / self.voxel_size).astype(np.int64)
        _, inserted = self._map.insert(o3c.Tensor(keys), [o3c.Tensor(p), o3c.Tensor(c)])
        new = inserted.numpy().astype(bool)
        order = np.lexsort(keys[new].T[::-1])  # deterministic order, independent of hashing
        return p[new][order], c[new][order]

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """Every voxel's point and colour (sorted by voxel key)."""
        import open3d.core as o3c

        idx = self._map.active_buf_indices().to(o3c.int64)
        keys = self._map.key_tensor()[idx].numpy()
        p = self._map.value_tensor(0)[idx].numpy()
        c = self._map.value_tensor(1)[idx].numpy()
        order = np.lexsort(keys.T[::-1])
        return p[order], c[order]

    @property
    def nbytes(self) -> int:
        """Approximate memory held by the map (hash capacity x entry size)."""
        return int(self._map.capacity()) * (3 * 8 + 3 * 4 + 3)
