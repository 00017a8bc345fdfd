"""Every level of the hybrid odometry sampled bilinearly (`subpixel`): the coarse levels stop once their steps are
small, and from far-off starts they land at least as near the truth as Open3D's nearest-pixel schedule.

Real hand-held frames (the first 90 of TUM fr1/rpy, with its motion-capture ground truth) registered from the
identity three frames apart: up to ~5 deg of turn between them, a harder start than the tracker's motion model gives.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenevggt.geometry import odometry_pyramid, subpixel_odometry
from rpy_fixture import rpy_frames
from scenevggt.geometry.rgbd_odometry import ITERATIONS, register, wrap

GAP = 3  # frames between the two of a pair


@pytest.fixture(scope="module")
def frames_with_truth(fixtures_dir: Path) -> list[tuple[tuple, np.ndarray]]:
    """Every third frame at the tracker's 320 px: (colour, depth, K) and the true camera-to-world pose."""
    return rpy_frames(fixtures_dir, step=GAP)


def _from_identity(pairs, subpixel: bool) -> tuple[np.ndarray, np.ndarray]:
    """Translation error against the truth (m) and fitness of each pair registered from the identity."""
    errors, fitness = [], []
    for (a, T_a), (b, T_b) in pairs:
        out = register(wrap(*a), wrap(*b), np.eye(4), subpixel=subpixel)
        E = np.linalg.inv(np.linalg.inv(T_a) @ T_b) @ out.T_source_target
        errors.append(np.linalg.norm(E[:3, 3]))
        fitness.append(out.fitness)
    return np.array(errors), np.array(fitness)


def test_from_far_off_starts_it_lands_at_least_as_near_the_truth(frames_with_truth):
    pairs = list(zip(frames_with_truth, frames_with_truth[1:]))
    theirs, their_fitness = _from_identity(pairs, subpixel=False)
    ours, our_fitness = _from_identity(pairs, subpixel=True)
    # measured over 29 pairs: median 11.9 -> 7.6 mm, mean fitness 0.662 -> 0.686 (the motion capture, its sync
    # with the camera and the frame's own motion leave a few mm in any registration)
    assert np.median(ours) <= np.median(theirs)
    assert our_fitness.mean() >= their_fitness.mean()


def test_coarse_levels_stop_once_their_steps_are_small(frames_with_truth, monkeypatch):
    """Consecutive pairs, each from the previous pair's answer (as the tracker's motion model would start it)."""
    iterations: dict[int, list[int]] = {}

    def counted_refine(source, target, K, T, max_iterations, *args):
        T, fitness, count = subpixel_odometry.refine_hybrid(source, target, K, T, max_iterations, *args)
        iterations.setdefault(target.grey_gradients_depth.shape[1], []).append(count)
        assert 1 <= count <= max_iterations
        return T, fitness, count

    monkeypatch.setattr(odometry_pyramid, "refine_hybrid", counted_refine)
    guess = np.eye(4)
    for (a, _), (b, _) in zip(frames_with_truth, frames_with_truth[1:]):
        out = register(wrap(*a), wrap(*b), guess)
        assert out.ok
        guess = out.T_source_target
    assert sorted(iterations) == [40, 80, 160, 320]  # every level is ours
    caps = dict(zip((40, 80, 160, 320), ITERATIONS))
    # measured: 4.7 / 2.8 / 3.0 iterations at 40 / 80 / 160 px (5.3 on the finest); without the early exit (or with
    # Open3D's kernel, whose steps never shrink below a fraction of a pixel) all of the caps, 30 / 20 / 10
    for width in (40, 80, 160):
        assert np.mean(iterations[width]) < 0.5 * caps[width]
