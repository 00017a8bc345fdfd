"""The voxel map: unprojection, one point per voxel, no growth when the camera revisits."""

from __future__ import annotations

import numpy as np

from data_schemas.records import CameraIntrinsics
from scenevggt.geometry.unproject import unproject
from scenevggt.geometry.voxel_map import VoxelMap
from scenevggt.testing.toy_scene import toy_frames


def test_unproject_inverts_projection():
    K = CameraIntrinsics(8, 6, 10.0, 12.0, 3.5, 2.5)
    depth = np.full((6, 8), 2.0, np.float32)
    depth[0, 0] = np.nan
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 3.0]
    rgb = np.arange(6 * 8 * 3, dtype=np.uint8).reshape(6, 8, 3)
    p, c = unproject(depth, rgb, K, T, np.ones((6, 8), bool))
    assert len(p) == 47
    uv = (p - T[:3, 3]) @ K.K.T
    uv = uv[:, :2] / uv[:, 2:]
    v, u = np.nonzero(np.isfinite(depth))
    np.testing.assert_allclose(uv, np.stack([u, v], 1), atol=1e-4)
    np.testing.assert_array_equal(c, rgb[v, u])
    p2, _ = unproject(depth, rgb, K, T, np.zeros((6, 8), bool))
    assert len(p2) == 0


def test_insert_reports_only_new_voxels():
    m = VoxelMap(0.1)
    pts = np.array([[0.01, 0.01, 0.01], [0.02, 0.03, 0.04], [0.51, 0.0, 0.0]], np.float32)
    cols = np.full((3, 3), 200, np.uint8)
    new, new_c = m.insert(pts, cols)
    assert len(new) == 2 and len(m) == 2 and new_c.dtype == np.uint8
    np.testing.assert_allclose(new[0], [0.015, 0.02, 0.025], atol=1e-6)  # the voxel mean
    again, _ = m.insert(pts + 0.001, cols)
    assert len(again) == 0 and len(m) == 2
    more, _ = m.insert(np.array([[-0.05, 0, 0]], np.float32), cols[:1])
    assert len(more) == 1 and len(m) == 3  # a world-aligned grid: -0.05 is another voxel than 0.01
    allp, _ = m.points()
    assert allp.shape == (3, 3)


def test_map_stops_growing_when_the_camera_revisits():
    """Three laps of a loop (ground-truth poses, hand tremor differs per lap): growth dies out."""
    lap = 60
    frames = toy_frames(3 * lap, 160, 120, loops=20 / (lap / 30))
    m = VoxelMap(0.05)
    sizes, capacity = [], []
    for f in frames:
        p, c = unproject(f.depth, f.rgb, f.intrinsics, f.gt_T_world_camera, np.ones(f.depth.shape, bool), 2)
        m.insert(p, c)
        sizes.append(len(m))
        capacity.append(m.nbytes)
    first, second, third = sizes[lap - 1], sizes[2 * lap - 1] - sizes[lap - 1], sizes[-1] - sizes[2 * lap - 1]
    assert first > 2000
    assert second < 0.05 * first and third < 0.01 * first and third < second, (first, second, third)
    assert capacity[-1] == capacity[2 * lap - 1]  # no reallocation in the last lap
