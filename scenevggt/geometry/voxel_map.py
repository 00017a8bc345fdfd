"""The global map: one point per occupied voxel of a world-aligned grid.

Memory is bounded by the scene's extent at the voxel size, not by the number of frames: a revisited
voxel adds nothing. Each block's newly occupied voxels are what the output channel receives.

Sorted numpy arrays rather than Open3D's hash map and voxel down-sampling: those keep Python's lock for
the whole call (50-80 ms a block on TUM fr1/rpy, on the main thread), which stalls the tracking thread
behind them; numpy's sorts and reductions let it go. A voxel's key packs its three integer coordinates
into one int64, in the same order as the coordinates themselves, so sorted keys are the voxels in
(x, y, z) order.
"""

from __future__ import annotations

import numpy as np

_FIELD_BITS = 21  # per coordinate: voxel indices in [-2^20, 2^20), +-31 km at 3 cm
_OFFSET = 1 << (_FIELD_BITS - 1)


def _pack(cells: list[np.ndarray]) -> np.ndarray:
    """Voxel coordinates (x, y, z columns, int64) -> int64 keys, ordered as the coordinates (x, then y, then z)."""
    for c in cells:
        if c.size and (int(c.min()) < -_OFFSET or int(c.max()) >= _OFFSET):
            raise ValueError(f"map point beyond +-{_OFFSET} voxels of the origin (a pose or depth far off the scene)")
    return ((cells[0] + _OFFSET) << (2 * _FIELD_BITS)) | ((cells[1] + _OFFSET) << _FIELD_BITS) | (cells[2] + _OFFSET)


class VoxelMap:
    def __init__(self, voxel_size: float) -> None:
        self.voxel_size = float(voxel_size)
        self._keys = np.zeros(0, np.int64)  # sorted
        self._points = np.zeros((0, 3), np.float32)  # in key order
        self._colors = np.zeros((0, 3), np.uint8)

    def __len__(self) -> int:
        return len(self._keys)

    def insert(self, points: np.ndarray, colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add points; returns the (voxel-mean) points and colours of voxels that were empty before, in key order.

        A voxel keeps the mean of the points of the block that first reached it."""
        if len(points) == 0:
            return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8)
        # Column by column: numpy gathers a column 7x faster than rows of three.
        axes = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
        shades_in = np.ascontiguousarray(np.asarray(colors).T)
        keys = _pack([np.floor(axis / np.float32(self.voxel_size)).astype(np.int64) for axis in axes])
        order = np.argsort(keys, kind="stable")  # a fixed summation order inside each voxel, on any CPU
        sorted_keys = keys[order]
        starts = np.flatnonzero(np.concatenate(([True], sorted_keys[1:] != sorted_keys[:-1])))
        counts = np.diff(np.append(starts, len(sorted_keys)))

        def voxel_means(columns: np.ndarray) -> np.ndarray:
            return np.stack([np.add.reduceat(c[order].astype(np.float64), starts) / counts for c in columns], axis=1)

        means = voxel_means(axes).astype(np.float32)
        shades = np.clip(np.rint(voxel_means(shades_in)), 0, 255).astype(np.uint8)
        cells = sorted_keys[starts]
        at = np.searchsorted(self._keys, cells)
        known = np.zeros(len(cells), bool)
        inside = at < len(self._keys)
        known[inside] = self._keys[at[inside]] == cells[inside]
        new = ~known
        self._keys = np.insert(self._keys, at[new], cells[new])
        self._points = np.insert(self._points, at[new], means[new], axis=0)
        self._colors = np.insert(self._colors, at[new], shades[new], axis=0)
        return means[new], shades[new]

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """Every voxel's point and colour (sorted by voxel key)."""
        return self._points.copy(), self._colors.copy()

    @property
    def nbytes(self) -> int:
        """Memory held by the map: keys, points and colours, exactly as many as there are voxels."""
        return int(self._keys.nbytes + self._points.nbytes + self._colors.nbytes)
