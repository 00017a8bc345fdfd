"""The finest odometry level sampled bilinearly (`subpixel_odometry`) against Open3D's nearest-pixel kernel."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from converters.synthetic.config import SynthConfig
from converters.synthetic.generate import iter_synthetic_frames
from data_schemas.transforms import rotation_angle
from scenevggt.geometry.rgbd_odometry import register, wrap
from scenevggt.geometry.rgbd_tracker import reject_depth_edges
from scenevggt.geometry.subpixel_odometry import refine_hybrid, source_points, target_maps


@pytest.fixture(scope="module")
def ideal_frames():
    """The first frames of the built-in scene with an ideal sensor (exact depth, no blur, a global shutter), their
    depth edges dropped as the tracker drops them (a bilinear lookup across an edge mixes two surfaces)."""
    frames = []
    for f in iter_synthetic_frames(SynthConfig(width=320, height=240), threads=1):
        frames.append((f.rgb, reject_depth_edges(f.depth, 0.05), f.intrinsics, f.T_world_camera))
        if len(frames) == 13:
            break
    return frames


def _errors(frames, subpixel: bool) -> tuple[np.ndarray, np.ndarray]:
    """Translation (m) and rotation (deg) errors of consecutive registrations from the identity."""
    trans, rot = [], []
    for (rgb_a, d_a, K, T_a), (rgb_b, d_b, _, T_b) in zip(frames, frames[1:]):
        out = register(wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K), np.eye(4), subpixel=subpixel)
        assert out.ok
        E = np.linalg.inv(np.linalg.inv(T_a) @ T_b) @ out.T_source_target
        trans.append(np.linalg.norm(E[:3, 3]))
        rot.append(np.degrees(rotation_angle(E[:3, :3])))
    return np.array(trans), np.array(rot)


def test_bilinear_finest_level_is_several_times_closer_to_the_truth(ideal_frames):
    nearest_t, nearest_r = _errors(ideal_frames, subpixel=False)
    ours_t, ours_r = _errors(ideal_frames, subpixel=True)
    # measured (medians of 12 pairs): rotation 0.115 -> 0.0049 deg, translation 5.6 -> 0.33 mm; both closer on all
    assert np.median(ours_r) < 0.1 * np.median(nearest_r) and np.median(ours_r) < 0.01
    assert np.median(ours_t) < 0.2 * np.median(nearest_t) and np.median(ours_t) < 0.001
    assert (ours_r < nearest_r).mean() >= 0.9 and (ours_t < nearest_t).mean() >= 0.9


def test_from_a_nudged_pose_it_lands_nearer_the_truth_than_the_nearest_pixel_kernel(ideal_frames):
    """One level only, ten iterations each, from 3 mm and 0.3 deg off the true relative pose."""
    (rgb_a, d_a, K, T_a), (rgb_b, d_b, _, T_b) = ideal_frames[0], ideal_frames[1]
    a, b = wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K)
    truth = np.linalg.inv(T_a) @ T_b  # the target camera in the source's
    nudge = np.eye(4)
    c, s = np.cos(np.radians(0.3)), np.sin(np.radians(0.3))
    nudge[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    nudge[:3, 3] = [0.002, -0.002, 0.001]
    start = truth @ nudge
    src = a.pyramid(6.0, 0.07).ready(0, ("points",))
    tgt = b.pyramid(6.0, 0.07).ready(0, ("maps",))
    T, fitness, _ = refine_hybrid(src.tensors["points"], tgt.tensors["maps"], src.K, np.linalg.inv(start), 10, 0.07,
                               0.05, 0.1)
    nearest = register(a, b, start, iterations=(10,), subpixel=False)

    def error(T_source_target: np.ndarray) -> tuple[float, float]:
        E = np.linalg.inv(truth) @ T_source_target
        return float(np.linalg.norm(E[:3, 3])), float(np.degrees(rotation_angle(E[:3, :3])))

    ours, theirs = error(np.linalg.inv(T)), error(nearest.T_source_target)
    assert fitness > 0.5 and nearest.ok
    # measured: 0.35 mm and 0.0057 deg against 5.4 mm and 0.091 deg
    assert ours[0] < 1e-3 and ours[1] < 0.012
    assert ours[0] < 0.2 * theirs[0] and ours[1] < 0.2 * theirs[1]


def test_same_bytes_every_time_and_on_threads(ideal_frames):
    (rgb_a, d_a, K, _), (rgb_b, d_b, _, _) = ideal_frames[0], ideal_frames[3]
    first = register(wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K), np.eye(4))
    for i in range(4):
        junk = [np.full((100 + 7 * i, 333), 1.0, np.float32) for _ in range(3)]  # move the allocator on
        again = register(wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K), np.eye(4))
        del junk
        assert again.T_source_target.tobytes() == first.T_source_target.tobytes() and again.fitness == first.fitness
    results: list = [None] * 3
    start = threading.Barrier(3)

    def run(k: int) -> None:  # each thread has its own buffers
        start.wait()
        results[k] = register(wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K), np.eye(4))

    threads = [threading.Thread(target=run, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(r.T_source_target.tobytes() == first.T_source_target.tobytes() for r in results)


def test_fitness_is_open3ds_inlier_fraction_and_no_overlap_fails(ideal_frames):
    (rgb_a, d_a, K, _), (rgb_b, d_b, _, _) = ideal_frames[0], ideal_frames[2]
    ours = register(wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K), np.eye(4))
    theirs = register(wrap(rgb_a, d_a, K), wrap(rgb_b, d_b, K), np.eye(4), subpixel=False)
    assert ours.ok and abs(ours.fitness - theirs.fitness) < 0.05
    hole = np.full_like(d_b, np.nan)
    hole[:3, :3] = 2.0  # nine pixels of depth: no system to solve
    lost = register(wrap(rgb_a, d_a, K), wrap(rgb_b, hole, K), np.eye(4))
    assert not lost.ok


def test_target_maps_mark_holes_and_their_neighbours_invalid_and_sources_take_a_checkerboard():
    depth = np.full((20, 30), 2.0, np.float32)
    depth[10, 14] = np.nan
    maps = target_maps(depth, np.zeros((20, 30), np.float32))
    valid = maps.depth_gradients_valid[..., 2]
    assert valid[10, 14] == 0 and valid[9:12, 13:16].sum() == 0 and valid.sum() == 20 * 30 - 9
    assert np.all(maps.grey_gradients_depth[..., 3][valid == 0] == 0)
    points = source_points(depth, np.zeros((20, 30), np.float32), np.array([[25, 0, 15], [0, 25, 10], [0, 0, 1.0]]))
    assert points.xyz.shape == (3, 20 * 30 // 2 - 1) and points.grey.shape == (299,) and points.pixels == 300
    u = points.xyz[0, :299] / points.xyz[2, :299] * 25 + 15
    v = points.xyz[1, :299] / points.xyz[2, :299] * 25 + 10
    assert np.allclose((np.round(u) + np.round(v)) % 2, 0)  # pixels whose row + column is even


def _reference_step(points, maps, K, T, trunc, depth_delta, intensity_delta):
    """One Gauss-Newton step written out in numpy, the slow and obvious way: the compiled loop must agree."""
    import cv2

    first, second = maps.grey_gradients_depth.astype(np.float64), maps.depth_gradients_valid.astype(np.float64)
    rows, cols = first.shape[:2]
    R, t = T[:3, :3].astype(np.float32), T[:3, 3].astype(np.float32)
    p = (R @ points.xyz + t[:, None]).astype(np.float32)
    z32 = p[2]
    u32 = np.float32(K[0, 0]) * p[0] * (np.float32(1) / z32) + np.float32(K[0, 2])
    v32 = np.float32(K[1, 1]) * p[1] * (np.float32(1) / z32) + np.float32(K[1, 2])
    keep = (z32 > 0) & (u32 >= 0) & (u32 <= cols - 1) & (v32 >= 0) & (v32 <= rows - 1)
    x, y, z, u, v = (c[keep].astype(np.float64) for c in (p[0], p[1], z32, u32, v32))
    u0, v0 = u.astype(int), v.astype(int)
    a, b = u - u0, v - v0
    u1, v1 = np.where(a > 0, u0 + 1, u0), np.where(b > 0, v0 + 1, v0)
    w = [(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b]

    def sample(image, c):
        return w[0] * image[v0, u0, c] + w[1] * image[v0, u1, c] + w[2] * image[v1, u0, c] + w[3] * image[v1, u1, c]

    diff = sample(first, 3) - z
    ok = (sample(second, 2) > 0.999) & (np.abs(diff) <= trunc)
    sl = np.sqrt(0.5)
    fxz, fyz = K[0, 0] * sl / z, K[1, 1] * sl / z
    H, g = np.zeros((6, 6)), np.zeros(6)
    for r, ga, gb, delta, depth_term in (((sample(first, 0) - points.grey[keep]) * sl, sample(first, 1),
                                          sample(first, 2), intensity_delta, False),
                                         (diff * sl, sample(second, 0), sample(second, 1), depth_delta, True)):
        c0, c1 = ga * fxz, gb * fyz
        c2 = -(c0 * x + c1 * y) / z
        J = np.stack([y * c2 - z * c1, z * c0 - x * c2, x * c1 - y * c0, c0, c1, c2])
        if depth_term:
            J[0] -= y * sl
            J[1] += x * sl
            J[5] -= sl
        weight = np.minimum(1.0, delta / np.maximum(np.abs(r), 1e-30)) * ok
        H += (J * weight) @ J.T
        g += (J * weight) @ r
    xi = -np.linalg.solve(H, g)
    E = np.eye(4)
    E[:3, :3] = cv2.Rodrigues(xi[:3].reshape(3, 1))[0]
    E[:3, 3] = xi[3:]
    return E @ T, ok.sum() / points.pixels


def test_the_compiled_step_is_the_normal_equations_written_out(ideal_frames):
    (rgb_a, d_a, K, _), (rgb_b, d_b, _, _) = ideal_frames[0], ideal_frames[2]
    for level in (0, 2):
        src = wrap(rgb_a, d_a, K).pyramid(6.0, 0.07).ready(level, ("points",))
        tgt = wrap(rgb_b, d_b, K).pyramid(6.0, 0.07).ready(level, ("maps",))
        start = np.eye(4)
        start[:3, 3] = [0.004, -0.002, 0.003]
        T, fitness, _ = refine_hybrid(src.tensors["points"], tgt.tensors["maps"], src.K, start, 1, 0.07, 0.05, 0.1)
        T_ref, fitness_ref = _reference_step(src.tensors["points"], tgt.tensors["maps"], src.K, start, 0.07, 0.05,
                                             0.1)
        assert fitness == pytest.approx(fitness_ref, abs=1e-12)
        assert np.abs(T - start).max() > 1e-4  # it moved
        np.testing.assert_allclose(T, T_ref, atol=1e-9)
