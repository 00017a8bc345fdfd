"""Scale estimation and block alignment against planted answers."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scenevggt.geometry.alignment import apply_delta, reference_delta, robust_delta, scale_extrinsics
from scenevggt.geometry.scale import confidence_mask, frame_scale, list_scale, sensor_mask


def random_pose(rng, t_scale=1.0):
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rng.normal(0, 0.5, 3))[0]
    T[:3, 3] = rng.normal(0, t_scale, 3)
    return T


def test_frame_scale_exact_without_noise():
    rng = np.random.default_rng(0)
    d = rng.uniform(0.5, 4, (30, 40)).astype(np.float32)
    assert frame_scale(d, 2.5 * d, np.ones(d.shape, bool)) == pytest.approx(2.5, rel=1e-6)
    assert np.isnan(frame_scale(d, d, np.zeros(d.shape, bool)))


def test_list_scale_recovers_planted_scale_under_noise_and_outliers():
    rng = np.random.default_rng(1)
    s_true = 0.37
    model, sensor, masks = [], [], []
    for j in range(11):
        z = rng.uniform(0.4, 5.0, (48, 64))
        m = z / s_true * (1 + rng.normal(0, 0.02, z.shape))  # model depth: wrong scale, noisy
        sens = z * (1 + rng.normal(0, 0.01, z.shape))
        bad = rng.random(z.shape) < 0.1  # sensor glitches: far outside near/far, masked away
        sens[bad] = rng.choice([0.02, 40.0], bad.sum())
        if j in (2, 7, 9):  # whole frames with a wrong depth (e.g. misregistered): median ignores them
            sens = sens * 3.0
        conf = np.where(rng.random(z.shape) < 0.05, 1.0, 3.0)  # low-confidence model pixels
        m[conf < 1.1] *= 5  # and those are wrong
        model.append(m.astype(np.float32))
        sensor.append(sens.astype(np.float32))
        masks.append(confidence_mask(conf, 1.1, 0.1) & sensor_mask(sens, 0.1, 10.0))
    s, per_frame = list_scale(model, sensor, masks)
    assert s == pytest.approx(s_true, rel=0.001)  # measured 0.03 % off
    assert per_frame[2] == pytest.approx(3 * s_true, rel=0.005)  # a corrupted frame, outvoted (measured 0.15 %)


def test_confidence_mask_threshold_then_drop_lowest_fraction():
    conf = np.linspace(1.0, 3.0, 1001)
    m = confidence_mask(conf, 1.1, 0.1)
    kept = conf[m]
    assert kept.min() > 1.1
    above = conf[conf > 1.1]
    assert len(kept) == pytest.approx(0.9 * len(above), abs=2)
    assert not confidence_mask(np.full(10, np.nan)).any()


def test_scale_extrinsics_scales_camera_centres():
    rng = np.random.default_rng(2)
    E = np.stack([np.linalg.inv(random_pose(rng)) for _ in range(4)])
    E[0] = np.eye(4)
    centres = np.linalg.inv(E)[:, :3, 3]
    np.testing.assert_allclose(np.linalg.inv(scale_extrinsics(E, 3.0))[:, :3, 3], 3.0 * centres, atol=1e-12)


def test_reference_delta_recovers_planted_transform_and_keeps_relative_poses():
    rng = np.random.default_rng(3)
    T_world = np.stack([random_pose(rng) for _ in range(6)])  # ground-truth camera-to-world
    E_world = np.linalg.inv(T_world)
    # The backend sees the list in the frame of its first camera (E_0 = I), unknown to it.
    E_list = E_world @ T_world[0]
    delta = reference_delta(E_list[0], E_world[0])
    np.testing.assert_allclose(delta, E_world[0], atol=1e-12)
    np.testing.assert_allclose(apply_delta(E_list, delta), E_world, atol=1e-10)


def test_robust_delta_exact_on_consistent_keyframes_and_ignores_a_translation_outlier():
    rng = np.random.default_rng(4)
    T_world = np.stack([random_pose(rng) for _ in range(5)])
    E_world = np.linalg.inv(T_world)
    planted = random_pose(rng)  # list frame -> world, unknown
    E_list = E_world @ planted
    np.testing.assert_allclose(robust_delta(E_list[:3], E_world[:3]), np.linalg.inv(planted), atol=1e-10)
    noisy_global = E_world[:3].copy()
    outlier = np.eye(4)
    outlier[:3, 3] = [0.5, -0.3, 0.2]
    noisy_global[1] = noisy_global[1] @ outlier  # one keyframe's stored pose is off by 0.5 m
    np.testing.assert_allclose(robust_delta(E_list[:3], noisy_global), np.linalg.inv(planted), atol=1e-10)
