"""CCMA written from its math: kernels, exact known answers, straight lines, circles, pose smoothing."""

from __future__ import annotations

import numpy as np
import pytest

from scenevggt.geometry.ccma import ccma, kernel, ma_half_widths
from scenevggt.geometry.pose_smoothing import smooth_poses
from data_schemas.transforms import rotation_angle


def circle(n: int, step: float, radius: float = 1.0, start: float = 0.0) -> np.ndarray:
    a = start + step * np.arange(n)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)], axis=1)


def test_kernels_by_hand():
    np.testing.assert_allclose(kernel(1, "hanning"), [0.25, 0.5, 0.25])
    # w=2: sin^2(pi j / 6), j = 1..5 = 1/4, 3/4, 1, 3/4, 1/4 -> / 3
    np.testing.assert_allclose(kernel(2, "hanning"), np.array([0.25, 0.75, 1.0, 0.75, 0.25]) / 3.0)
    np.testing.assert_allclose(kernel(2, "pascal"), np.array([1, 4, 6, 4, 1]) / 16.0)
    np.testing.assert_allclose(kernel(0, "hanning"), [1.0])
    for w in range(6):
        assert kernel(w).sum() == pytest.approx(1.0)


def test_hand_computed_circle_case():
    """7 points on the unit circle, w_ma = w_cc = 1, mode none: one output.

    The MA of equally spaced circle points lies on a circle of radius r = 0.5 + 0.5 cos(a) (kernel
    1/4, 1/2, 1/4), so plain MA gives (r, 0); CCMA's shrink model is exact for circles, so it
    pushes the centre point back out by 1 - r to (1, 0).
    """
    a = 0.2
    pts = circle(7, a, start=-3 * a)
    r = 0.5 + 0.5 * np.cos(a)
    np.testing.assert_allclose(ccma(pts, 1, 1, mode="none", cc_mode=False)[2], [r, 0.0, 0.0], atol=1e-12)
    out = ccma(pts, 1, 1, mode="none")
    assert out.shape == (1, 3)
    np.testing.assert_allclose(out[0], [1.0, 0.0, 0.0], atol=1e-12)


def test_hand_computed_moving_average_on_a_bend():
    """MA only, w=1, on (0,0),(1,0),(1,1): the middle point is (0+2*1+1)/4, (0+0+1)/4."""
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    out = ccma(pts, 1, 0, mode="none", cc_mode=False)
    np.testing.assert_allclose(out, [[0.75, 0.25]])


@pytest.mark.parametrize("mode", ["padding", "fill_boundary", "none"])
def test_straight_line_unchanged(mode):
    t = np.linspace(0, 2, 25)[:, None]
    line = np.array([0.1, -0.2, 0.3]) + t * np.array([1.0, 0.5, -0.25])
    out = ccma(line, 5, 3, mode=mode)
    if mode == "none":
        np.testing.assert_allclose(out, line[9:-9], atol=1e-12)
    elif mode == "fill_boundary":
        np.testing.assert_allclose(out, line, atol=1e-12)
    else:  # padding repeats the ends, which bends the line ends only
        np.testing.assert_allclose(out[9:-9], line[9:-9], atol=1e-12)


def test_circle_radius_kept_far_better_than_moving_average():
    pts = circle(60, 0.12)
    ccma_r = np.linalg.norm(ccma(pts, 5, 3, mode="none")[:, :2], axis=1)
    ma_r = np.linalg.norm(ccma(pts, 5, 0, mode="none", cc_mode=False)[:, :2], axis=1)
    ccma_err = np.abs(ccma_r - 1).max()
    ma_err = np.abs(ma_r - 1).max()
    assert ma_err > 0.02  # a plain MA shrinks the circle visibly
    assert ccma_err < ma_err / 50


def test_circle_with_noise_smoothed_and_unbiased():
    rng = np.random.default_rng(0)
    pts = circle(80, 0.08) + rng.normal(0, 0.005, (80, 3)) * [1, 1, 0]
    out = ccma(pts, 5, 3, mode="fill_boundary")
    r_out = np.linalg.norm(out[10:-10, :2], axis=1)
    assert abs(r_out.mean() - 1.0) < 0.003
    assert r_out.std() < np.linalg.norm(pts[10:-10, :2], axis=1).std()


def test_short_paths_and_end_points():
    pts = circle(2, 0.1)
    np.testing.assert_array_equal(ccma(pts), pts)
    for n in (3, 5, 11):
        pts = circle(n, 0.1)
        out = ccma(pts, 5, 3, mode="fill_boundary")
        assert out.shape == pts.shape
        np.testing.assert_array_equal(out[[0, -1]], pts[[0, -1]])
        assert np.abs(np.linalg.norm(out[:, :2], axis=1) - 1).max() < 0.006  # measured 0.0025
    with pytest.raises(ValueError, match="at least 19"):
        ccma(circle(11, 0.1), 5, 3, mode="none")


def test_deterministic():
    pts = np.random.default_rng(3).normal(size=(30, 3))
    assert ccma(pts).tobytes() == ccma(pts.copy()).tobytes()


def test_ma_half_widths_fill_boundary():
    w = ma_half_widths(20, 5, 3)
    assert w[0] == 0 and w[-1] == 0
    # reach h = 1..9 uses (0,0)->MA 1, (1,0), (1,1), (2,1), (2,2), (3,2), (3,3), (4,3), (5,3)
    assert list(w[1:10]) == [1, 1, 1, 2, 2, 3, 3, 4, 5]
    assert list(w[9:11]) == [5, 5]


def _poses_on_circle(n, step, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    T = np.repeat(np.eye(4)[None], n, 0)
    for i in range(n):
        a = step * i
        T[i, :3, 3] = [np.cos(a), np.sin(a), 0.0]
        yaw = a + noise * rng.normal()
        T[i, :3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    return T


def test_pose_smoothing_keeps_clean_trajectory_and_smooths_rotation_noise():
    clean = _poses_on_circle(11, 0.05)
    out = smooth_poses(clean)
    err = np.linalg.norm(out[:, :3, 3] - clean[:, :3, 3], axis=1)
    assert err[2:-2].max() < 1e-9  # CCMA is exact on a uniformly sampled circle
    assert err[[1, -2]].max() < 1e-3  # next to the ends only a 3-point MA fits: (1 - cos a) / 2
    # Rotations sampled uniformly along a constant-rate turn: the weighted mean is the middle one.
    assert max(rotation_angle(a.T @ b) for a, b in zip(out[:, :3, :3], clean[:, :3, :3])) < 6e-8  # measured 2.1e-8
    noisy = _poses_on_circle(11, 0.05, noise=0.02)
    sm = smooth_poses(noisy)
    err_raw = [rotation_angle(a.T @ b) for a, b in zip(noisy[1:-1, :3, :3], clean[1:-1, :3, :3])]
    err_sm = [rotation_angle(a.T @ b) for a, b in zip(sm[1:-1, :3, :3], clean[1:-1, :3, :3])]
    assert np.mean(err_sm) < 0.8 * np.mean(err_raw)
    for R in sm[:, :3, :3]:
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    assert smooth_poses(noisy[:2]).tobytes() == noisy[:2].tobytes()
