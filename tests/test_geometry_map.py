"""The voxel map: unprojection, one point per voxel, no growth when the camera revisits."""

from __future__ import annotations

import numpy as np
import pytest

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
    sizes, held = [], []
    for f in frames:
        p, c = unproject(f.depth, f.rgb, f.intrinsics, f.gt_T_world_camera, np.ones(f.depth.shape, bool), 2)
        m.insert(p, c)
        sizes.append(len(m))
        held.append(m.nbytes)
    first, second, third = sizes[lap - 1], sizes[2 * lap - 1] - sizes[lap - 1], sizes[-1] - sizes[2 * lap - 1]
    assert first > 2000
    assert second < 0.05 * first and third < 0.01 * first and third < second, (first, second, third)
    assert held == [n * (8 + 12 + 3) for n in sizes]  # memory is the voxels (key, point, colour), nothing per frame


def test_insert_returns_each_new_voxels_mean_in_key_order_against_a_brute_force_reference():
    rng = np.random.default_rng(3)
    size = 0.1
    m = VoxelMap(size)
    seen: dict[tuple[int, int, int], None] = {}
    for block in range(4):
        pts = (rng.normal(0, 0.4, (3000, 3)) + block * 0.2).astype(np.float32)
        cols = rng.integers(0, 256, (3000, 3), dtype=np.uint8)
        got, got_c = m.insert(pts, cols)
        cells = np.floor(pts / np.float32(size)).astype(np.int64)
        groups: dict[tuple[int, int, int], list[int]] = {}
        for i, cell in enumerate(map(tuple, cells)):
            groups.setdefault(cell, []).append(i)
        fresh = sorted(cell for cell in groups if cell not in seen)  # (x, y, z) order
        assert len(got) == len(fresh) > 0
        for k, cell in enumerate(fresh):
            members = groups[cell]
            np.testing.assert_allclose(got[k], pts[members].astype(np.float64).mean(0), atol=1e-6)
            np.testing.assert_array_equal(got_c[k], np.rint(cols[members].astype(np.float64).mean(0)))
            seen[cell] = None
        assert len(m) == len(seen)
    allp, allc = m.points()
    assert len(allp) == len(seen) and allc.dtype == np.uint8
    keys = np.floor(allp / np.float32(size)).astype(np.int64)
    assert [tuple(k) for k in keys] == sorted(seen)  # every voxel once, in key order


def test_a_point_far_outside_the_grid_is_refused():
    m = VoxelMap(0.03)
    with pytest.raises(ValueError, match="beyond"):
        m.insert(np.array([[1e6, 0.0, 0.0]], np.float32), np.zeros((1, 3), np.uint8))
    assert len(m) == 0
