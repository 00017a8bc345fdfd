"""The one camera module: round trips, known answers for every depth-test rule, missing depth, bad calls."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from data_schemas.camera import (DepthTest, DepthTolerance, InvalidDepth, depth_pixels, depth_test_passes,
                                 pixel_rays, project, reproject_depth, transform_points, unproject, valid_depth)
from data_schemas.records import CameraIntrinsics

K = CameraIntrinsics(80, 60, 100.0, 110.0, 40.0, 30.0)


def random_pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


def test_unproject_then_project_returns_the_pixels_and_depths():
    rng = np.random.default_rng(0)
    u, v = rng.uniform(0, 79, 500), rng.uniform(0, 59, 500)
    z = rng.uniform(0.2, 8.0, 500)
    T = random_pose(rng)
    world = unproject(u, v, z, K, T)
    p = project(world, K, T)
    np.testing.assert_allclose(p.u, u, atol=1e-9)
    np.testing.assert_allclose(p.v, v, atol=1e-9)
    np.testing.assert_allclose(p.z, z, rtol=1e-12)
    assert p.inside.all() and p.visible.all()
    np.testing.assert_array_equal(p.ui, np.round(u))
    # the world points are the camera points moved by the pose
    np.testing.assert_allclose(world, unproject(u, v, z, K) @ T[:3, :3].T + T[:3, 3], atol=1e-12)


def test_projection_known_answer_and_image_bounds():
    cam = np.array([[0.1, 0.2, 1.0],    # u = 100*0.1 + 40 = 50, v = 110*0.2 + 30 = 52
                    [0.0, 0.0, -1.0],   # behind the camera
                    [0.0, 0.0, 5e-7],   # in front but nearer than min_depth
                    [0.394, 0.0, 1.0],  # u = 79.4: nearest pixel 79, inside
                    [0.396, 0.0, 1.0],  # u = 79.6: nearest pixel 80, outside
                    [-0.404, 0.0, 1.0]])  # u = -0.4: nearest pixel 0 (rounds to -0), inside
    p = project(cam, K)
    assert (p.u[0], p.v[0], p.ui[0], p.vi[0]) == pytest.approx((50.0, 52.0, 50, 52))
    assert p.inside.tolist() == [True, False, False, True, False, True]
    assert not project(cam[:1], K, min_depth=1.5).inside[0]  # min_depth is the near plane
    # a camera moved 1 m along +x sees the point 1 m to its left
    T = np.eye(4)
    T[0, 3] = 1.0
    assert project([[1.1, 0.2, 1.0]], K, T).u[0] == pytest.approx(50.0)


def test_image_size_comes_from_the_depth_map_when_given():
    p = project([[0.5, 0.0, 1.0]], K, depth=np.ones((60, 100), np.float32))  # u = 90: outside K, inside depth
    assert p.inside[0]
    assert not project([[0.5, 0.0, 1.0]], K).inside[0]


@pytest.mark.parametrize("observed, rule, tolerance, expected", [
    (2.05, DepthTest.NOT_BEHIND, DepthTolerance(0.1), True),    # just in front of the surface
    (1.95, DepthTest.NOT_BEHIND, DepthTolerance(0.1), True),    # 5 cm behind, within 10 cm
    (1.80, DepthTest.NOT_BEHIND, DepthTolerance(0.1), False),   # 20 cm behind: occluded
    (3.00, DepthTest.NOT_BEHIND, DepthTolerance(0.1), True),    # far in front of the surface: still seen
    (1.85, DepthTest.NOT_BEHIND, DepthTolerance(0.0, 0.1), True),   # tolerance 0.1 x 2 m = 20 cm
    (1.75, DepthTest.NOT_BEHIND, DepthTolerance(0.0, 0.1), False),
    (1.75, DepthTest.NOT_BEHIND, DepthTolerance(0.1, 0.1), True),   # 10 cm + 20 cm
    (2.05, DepthTest.ON_SURFACE, DepthTolerance(0.1), True),
    (1.95, DepthTest.ON_SURFACE, DepthTolerance(0.1), True),
    (3.00, DepthTest.ON_SURFACE, DepthTolerance(0.1), False),   # the surface seen is not the point
    (1.80, DepthTest.ON_SURFACE, DepthTolerance(0.1), False),
    (0.50, DepthTest.NONE, DepthTolerance(0.1), True),          # no test: the occluder is ignored
])
def test_depth_test_known_answers(observed, rule, tolerance, expected):
    depth = np.full((60, 80), observed, np.float32)
    p = project([[0.0, 0.0, 2.0]], K, depth=depth, depth_test=rule, tolerance=tolerance)
    assert p.inside[0] and bool(p.visible[0]) is expected
    assert bool(depth_test_passes(np.array([2.0]), np.array([observed], np.float32), rule, tolerance)[0]) is expected


@pytest.mark.parametrize("rule", [DepthTest.NOT_BEHIND, DepthTest.ON_SURFACE])
def test_missing_depth_decides_by_the_named_rule(rule):
    depth = np.full((60, 80), np.nan, np.float32)
    point = [[0.0, 0.0, 2.0]]
    assert not project(point, K, depth=depth, depth_test=rule, tolerance=DepthTolerance(1.0)).visible[0]
    assert project(point, K, depth=depth, depth_test=rule, invalid_depth=InvalidDepth.VISIBLE).visible[0]
    # an infinite depth is a measurement (a surface at infinity): nothing in front, not on the surface
    inf = np.full((60, 80), np.inf, np.float32)
    assert bool(project(point, K, depth=inf, depth_test=rule).visible[0]) is (rule is DepthTest.NOT_BEHIND)


def test_points_outside_the_image_are_never_visible_even_when_missing_depth_counts_as_visible():
    depth = np.full((60, 80), np.nan, np.float32)
    p = project([[0.0, 0.0, -2.0], [5.0, 0.0, 1.0]], K, depth=depth, depth_test=DepthTest.NOT_BEHIND,
                invalid_depth=InvalidDepth.VISIBLE)
    assert p.visible.tolist() == [False, False]


def test_depth_test_without_a_depth_map_is_an_error():
    with pytest.raises(ValueError, match="needs the observed depth"):
        project([[0.0, 0.0, 1.0]], K, depth_test=DepthTest.ON_SURFACE)


def test_empty_point_sets():
    p = project(np.zeros((0, 3)), K, np.eye(4), depth=np.ones((60, 80)), depth_test=DepthTest.NOT_BEHIND)
    assert p.u.shape == (0,) and p.visible.shape == (0,)
    assert unproject(np.zeros(0), np.zeros(0), np.zeros(0), K, np.eye(4)).shape == (0, 3)


def test_valid_depth_and_depth_pixels():
    depth = np.array([[1.0, np.nan, 0.0, 2.0],
                      [-1.0, 3.0, np.inf, 9.0]], np.float32)
    assert valid_depth(depth).tolist() == [[True, False, False, True], [False, True, False, True]]
    assert valid_depth(depth, max_depth=5.0)[1].tolist() == [False, True, False, False]
    u, v, z = depth_pixels(depth, max_depth=5.0)
    assert (u.tolist(), v.tolist(), z.tolist()) == ([0, 3, 1], [0, 0, 1], [1.0, 2.0, 3.0])
    u, v, z = depth_pixels(depth, stride=2)  # pixels (0,0) and (2,0): only the first has depth
    assert (u.tolist(), v.tolist(), z.tolist()) == ([0], [0], [1.0])
    mask = np.zeros(depth.shape, bool)
    mask[1, 3] = True
    assert depth_pixels(depth, mask=mask)[0].tolist() == [3]
    assert z.dtype == np.float64 and u.dtype == np.int64


def test_transform_points_matches_the_matrix_product():
    rng = np.random.default_rng(1)
    T, pts = random_pose(rng), rng.normal(size=(50, 3))
    np.testing.assert_allclose(transform_points(T, pts), pts @ T[:3, :3].T + T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(transform_points(np.linalg.inv(T), transform_points(T, pts)), pts, atol=1e-12)


def test_pixel_rays_have_unit_depth_and_pass_through_their_pixels():
    rays = pixel_rays(K)
    assert rays.shape == (60 * 80, 3) and (rays[:, 2] == 1.0).all()
    np.testing.assert_array_equal(rays[30 * 80 + 40], [0.0, 0.0, 1.0])  # the principal point
    p = project(rays * 3.0, K)
    np.testing.assert_allclose(p.u.reshape(60, 80), np.tile(np.arange(80), (60, 1)), atol=1e-9)
    np.testing.assert_allclose(p.v.reshape(60, 80), np.tile(np.arange(60)[:, None], (1, 80)), atol=1e-9)


def test_flow_tracks_prediction_is_the_camera_round_trip():
    """The LK seed: frame-0 pixels at their depth, seen from a camera moved 0.2 m right (u shifts by fx 0.2 / z)."""
    from scenevggt.geometry.flow_tracks import predict_tracks

    depth0 = np.full((60, 80), 2.0, np.float32)
    depth0[10, 10] = np.nan
    T1 = np.eye(4)
    T1[0, 3] = 0.2
    query = np.array([[40.0, 30.0], [12.5, 50.0], [10.0, 10.0]])
    pred, pred_z = predict_tracks(query, depth0, [K.K, K.K], np.stack([np.eye(4), T1]))
    np.testing.assert_allclose(pred[0, :2], query[:2], atol=1e-9)
    np.testing.assert_allclose(pred[1, :2], query[:2] - [[10.0, 0.0]], atol=1e-9)  # 100 * 0.2 / 2
    np.testing.assert_allclose(pred_z[:, :2], 2.0)
    assert np.isnan(pred[:, 2]).all() and np.isnan(pred_z[:, 2]).all()  # no depth at the query: no prediction


# (u - cx) / fx: an unprojection; fx * x / z + cx or x / z * fx + cx: a projection (K.cx, intr.cx, K[0, 2] ...)
PINHOLE_FORMULA = re.compile(r"-\s*[\w.]*(\.cx|\[0, 2\])\s*\)\s*/|(\.fx|\[0, 0\])\s*\*[^\n]*/[^\n]*\+\s*[\w.]*(\.cx|\[0, 2\])"
                             r"|/[^\n]*\*\s*[\w.]*(\.fx|\[0, 0\])\s*\+\s*[\w.]*(\.cx|\[0, 2\])")
# not yet moved: the lead is rewriting depth_timing.py with the tracker; sensor_depth maps colour pixels to
# depth-camera pixels (K_depth K_colour^-1, float32 for cv2.remap), a resampling and not a projection
PENDING = {"scenevggt/geometry/sensor_depth.py"}


def test_pinhole_formula_is_written_only_in_the_camera_module():
    root = Path(__file__).resolve().parents[1]
    found = [f"{path.relative_to(root)}:{n}" for folder in ("scenevggt", "converters", "recorders", "data_schemas")
             for path in sorted((root / folder).rglob("*.py"))
             if path.relative_to(root).as_posix() not in PENDING | {"data_schemas/camera.py"}
             for n, line in enumerate(path.read_text().splitlines(), 1) if PINHOLE_FORMULA.search(line)]
    assert found == []


@pytest.mark.parametrize("line", ["x = (u - intrinsics.cx) / intrinsics.fx * z",
                                  "u = K.fx * c[:, 0] / zc + K.cx",
                                  "uc = np.rint(P[:, 0] / zc * K[0, 0] + K[0, 2])",
                                  "d = (u - K[0, 2]) / K[0, 0]"])
def test_the_formula_guard_sees_each_way_of_writing_it(line):
    assert PINHOLE_FORMULA.search(line)


def test_reproject_depth_agrees_with_unproject_then_project_with_the_nearest_surface_winning():
    """reproject_depth works in float32: it agrees with the float64 point-by-point reference to float32 rounding,
    except where a point projects to within rounding of a pixel border (a handful of pixels in 19200)."""
    rng = np.random.default_rng(5)
    Kr = CameraIntrinsics(160, 120, 131.2, 130.8, 79.6, 60.3)
    for trial in range(6):
        depth = (0.3 + 5 * rng.random((120, 160))).astype(np.float32)
        depth[rng.random(depth.shape) < 0.3] = np.nan
        depth[rng.random(depth.shape) < 0.05] = 0.0
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
        T[:3, 3] = rng.normal(0, 0.05, 3)
        u, v, z = depth_pixels(depth)
        seen = project(unproject(u, v, z, Kr), Kr, np.linalg.inv(T))
        expected = np.full(depth.size, np.inf, np.float32)
        for i in np.flatnonzero(seen.inside):  # one point at a time: the nearest of those landing on a pixel
            k = seen.vi[i] * 160 + seen.ui[i]
            expected[k] = min(expected[k], np.float32(seen.z[i]))
        expected[np.isinf(expected)] = np.nan
        got = reproject_depth(depth, Kr, T)
        expected = expected.reshape(depth.shape)
        agree = np.isclose(got, expected, rtol=1e-6, atol=0, equal_nan=True)
        assert np.count_nonzero(~agree) <= 4, f"trial {trial}: {np.count_nonzero(~agree)} pixels differ"
        assert np.count_nonzero(np.isfinite(expected)) > 0.4 * depth.size  # the comparison covers many pixels
