"""Every level of the hybrid odometry sampled bilinearly (`subpixel`): the coarse levels stop once their steps are
small, and from far-off starts they land at least as near the truth as Open3D's nearest-pixel schedule.

Real hand-held frames (the first 90 of TUM fr1/rpy, with its motion-capture ground truth) registered from the
identity three frames apart: up to ~5 deg of turn between them, a harder start than the tracker's motion model gives.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from data_schemas.records import CameraIntrinsics
from scenevggt.geometry import odometry_pyramid, subpixel_odometry
from scenevggt.geometry.rgbd_odometry import ITERATIONS, downsample, register, wrap

TUM_FR1 = CameraIntrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)
GAP = 3  # frames between the two of a pair


@pytest.fixture(scope="module")
def frames_with_truth(fixtures_dir: Path) -> list[tuple[tuple, np.ndarray]]:
    """Every third frame at the tracker's 320 px: (colour, depth, K) and the true camera-to-world pose."""
    folder = fixtures_dir / "tum_fr1_rpy_first90"

    def rows(name: str) -> list[list[str]]:
        return [line.split() for line in (folder / name).read_text().splitlines() if not line.startswith("#")]

    depths = [(float(t), p) for t, p in rows("depth.txt")]
    truth = np.array([[float(x) for x in row] for row in rows("groundtruth.txt")])
    out = []
    for t, path in [(float(t), p) for t, p in rows("rgb.txt")][::GAP]:
        _, depth_path = min(depths, key=lambda d: abs(d[0] - t))
        rgb = cv2.cvtColor(cv2.imread(str(folder / path)), cv2.COLOR_BGR2RGB)
        raw = cv2.imread(str(folder / depth_path), cv2.IMREAD_UNCHANGED).astype(np.float32) / 5000.0
        depth = np.where(raw > 0, raw, np.nan).astype(np.float32)
        row = truth[np.argmin(np.abs(truth[:, 0] - t))]  # 100 Hz motion capture: within 5 ms
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(row[4:8]).as_matrix()
        T[:3, 3] = row[1:4]
        out.append((downsample(rgb, depth, TUM_FR1, 320), T))
    return out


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
        T, fitness, count = subpixel_odometry.refine_hybrid_counted(source, target, K, T, max_iterations, *args)
        iterations.setdefault(target.grey_gradients_depth.shape[1], []).append(count)
        assert 1 <= count <= max_iterations
        return T, fitness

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
