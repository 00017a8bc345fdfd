"""The odometry's own pyramids: Open3D's algorithm, the same answer at every call.

Open3D's `rgbd_odometry_multi_scale` builds its image pyramid with IPP, whose Gaussian gives one of two
results for the same input depending on where the buffers lie; the same registration seven times in one process
gave two or three different poses, and a whole replay of the same input twice differed by centimetres.
`odometry_pyramid` builds the levels itself and runs Open3D's one-iteration kernels on them.
"""

from __future__ import annotations

import threading
from pathlib import Path

import cv2
import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics
from rpy_fixture import rpy_frames
from scenevggt.geometry.keyframe_graph import _side_by_side
from scenevggt.geometry.odometry_pyramid import pyrdown_depth, pyrdown_image, sobel
from scenevggt.geometry.rgbd_odometry import (OdometryImage, register, register_colour_only,
                                              valid_depth_fraction, wrap)



def _reference_pyrdown_depth(depth: np.ndarray, depth_diff: float) -> np.ndarray:
    """Open3D's PyrDownDepth kernel, pixel by pixel, as its source reads (NaN fill)."""
    rows, cols = depth.shape
    taps = (np.float32(0.375), np.float32(0.25), np.float32(0.0625))
    out = np.full((rows // 2, cols // 2), np.nan, np.float32)
    for y in range(rows // 2):
        for x in range(cols // 2):
            centre = depth[2 * y, 2 * x]
            v_sum = w_sum = np.float32(0)
            for yk in range(max(0, 2 * y - 2), min(rows - 1, 2 * y + 2) + 1):
                for xk in range(max(0, 2 * x - 2), min(cols - 1, 2 * x + 2) + 1):
                    v = depth[yk, xk]
                    if abs(v - centre) < np.float32(depth_diff):  # False where either is NaN
                        w = taps[abs(xk - 2 * x)] * taps[abs(yk - 2 * y)]
                        v_sum = np.float32(v_sum + w * v)
                        w_sum = np.float32(w_sum + w)
            if w_sum != 0:
                out[y, x] = v_sum / w_sum
    return out


@pytest.mark.parametrize("shape", [(14, 18), (13, 17), (6, 5)])
def test_depth_pyramid_is_open3ds_kernel_to_the_bit(shape):
    rng = np.random.default_rng(shape[0])
    depth = rng.uniform(0.5, 3.0, shape).astype(np.float32)
    depth[rng.uniform(size=shape) < 0.15] = np.nan  # holes
    depth[:, shape[1] // 2:] += 0.5  # a depth edge the mean must not cross
    depth[rng.uniform(size=shape) < 0.1] += np.float32(0.1)  # steps inside the 0.14 m window
    ours, reference = pyrdown_depth(depth, 0.14), _reference_pyrdown_depth(depth, 0.14)
    assert ours.shape == (shape[0] // 2, shape[1] // 2)
    assert np.array_equal(ours, reference, equal_nan=True)
    assert np.isfinite(ours).any() and np.isnan(ours).any()


def test_image_pyramid_matches_open3ds_to_a_rounding_and_the_gradients_are_its_own():
    import open3d as o3d
    import open3d.core as o3c

    rng = np.random.default_rng(0)
    grey = cv2.GaussianBlur(rng.uniform(0, 1, (60, 80)).astype(np.float32), (7, 7), 2)
    image = o3d.t.geometry.Image(o3c.Tensor(grey[..., None]))
    assert np.allclose(pyrdown_image(grey), image.pyrdown().as_tensor().numpy()[..., 0], atol=1e-6, rtol=0)
    for ours, theirs in zip(sobel(grey), image.filter_sobel()):
        assert np.array_equal(ours, theirs.as_tensor().numpy()[..., 0])


@pytest.fixture(scope="module")
def real_frames(fixtures_dir: Path) -> list[tuple[np.ndarray, np.ndarray, CameraIntrinsics]]:
    """Real fr1/rpy frames (each colour with its nearest depth) at the tracker's 320 px working width."""
    return [frame for frame, _ in rpy_frames(fixtures_dir, step=3, stop=24)]


def _open3d_multi_scale(source: OdometryImage, target: OdometryImage, init_T_source_target: np.ndarray | None = None,
                        colour_only: bool = False, levels: tuple[int, ...] | None = None) -> tuple[np.ndarray, float]:
    """Open3D's own call, as `register` made it before (hybrid; or intensity with the colour-only loss)."""
    import open3d.core as o3c
    from open3d.t.pipelines import odometry

    from scenevggt.geometry.determinism import open3d_single_thread
    from scenevggt.geometry.rgbd_odometry import ITERATIONS

    criteria = [odometry.OdometryConvergenceCriteria(i) for i in (levels or ITERATIONS)]
    init = np.linalg.inv(init_T_source_target if init_T_source_target is not None else np.eye(4))
    method = odometry.Method.Intensity if colour_only else odometry.Method.Hybrid
    loss = odometry.OdometryLossParams(depth_outlier_trunc=1e6) if colour_only else odometry.OdometryLossParams()
    with open3d_single_thread():
        result = odometry.rgbd_odometry_multi_scale(
            source.open3d_rgbd(), target.open3d_rgbd(), o3c.Tensor(source.intrinsics.K, o3c.float64), o3c.Tensor(init, o3c.float64),
            1.0, 6.0, criteria, method, loss)
    return np.linalg.inv(result.transformation.numpy()), result.fitness / valid_depth_fraction(source, 6.0)


def test_registration_is_open3ds_to_within_its_own_spread(real_frames):
    for (a, b) in zip(real_frames, real_frames[1:]):
        source, target = wrap(*a), wrap(*b)
        ours = register(source, target, np.eye(4), subpixel=False)  # Open3D's nearest-pixel kernel on every level
        T, fitness = _open3d_multi_scale(wrap(*a), wrap(*b))
        assert ours.ok and fitness > 0.5
        assert np.abs(ours.T_source_target[:3, 3] - T[:3, 3]).max() < 1e-3  # metres
        assert np.abs(ours.T_source_target[:3, :3] - T[:3, :3]).max() < 1e-3
        assert abs(ours.fitness - fitness) < 5e-3


def test_a_one_level_registration_is_open3ds_to_the_bit(real_frames):
    """No pyramid step on the finest level: the same grey, gradients, vertex map, kernel and schedule."""
    for (a, b) in zip(real_frames, real_frames[2:]):
        ours = register(wrap(*a), wrap(*b), np.eye(4), iterations=(5,), subpixel=False)
        T, fitness = _open3d_multi_scale(wrap(*a), wrap(*b), levels=(5,))
        assert ours.T_source_target.tobytes() == T.tobytes() and ours.fitness == fitness


def test_the_same_registration_gives_the_same_bytes_every_time(real_frames):
    a, b = real_frames[0], real_frames[2]
    first = register(wrap(*a), wrap(*b), np.eye(4))
    assert first.ok
    for i in range(6):
        junk = [np.full((240 + i, 320 + 3 * i), 7.0, np.float32) for _ in range(4)]  # move the allocator on
        again = register(wrap(*a), wrap(*b), np.eye(4))  # fresh images: pyramids built again
        del junk
        assert again.T_source_target.tobytes() == first.T_source_target.tobytes() and again.fitness == first.fitness
    source, target = wrap(*a), wrap(*b)
    register(source, target, np.eye(4))
    cached = register(source, target, np.eye(4))  # both pyramids kept on the images
    assert cached.T_source_target.tobytes() == first.T_source_target.tobytes()
    assert len(source.pyramids) == len(target.pyramids) == 1


def test_colour_only_registration_is_repeatable_and_open3ds(real_frames):
    a, b = real_frames[0], real_frames[1]
    guess = register(wrap(*a), wrap(*b), np.eye(4)).T_source_target  # as the tracker's motion model would
    outs = [register_colour_only(wrap(*a), b[0], b[2], guess) for _ in range(3)]
    assert all(out.ok for out in outs)
    assert len({out.T_source_target.tobytes() for out in outs}) == 1
    T, fitness = _open3d_multi_scale(wrap(*a), wrap(b[0], np.ones(b[0].shape[:2], np.float32), b[2]), guess,
                                     colour_only=True)
    assert np.abs(outs[0].T_source_target[:3, 3] - T[:3, 3]).max() < 1e-3
    assert abs(outs[0].fitness - fitness) < 5e-3


def test_threads_sharing_a_new_target_build_its_pyramid_once(real_frames):
    """Loop candidates register against the same new keyframe on threads, before it has a pyramid."""
    sources = [wrap(*f) for f in real_frames[1:4]]
    guesses = [np.eye(4)] * 3

    def reg(source, target, guess):
        out = register(source, target, guess)
        return out.T_source_target, out.fitness

    lone = [reg(wrap(*f), wrap(*real_frames[0]), np.eye(4)) for f in real_frames[1:4]]
    for _ in range(3):
        target = wrap(*real_frames[0])  # no pyramid yet: the threads race to build it
        start = threading.Barrier(3)

        def racing(source, target, guess):
            start.wait()
            return reg(source, target, guess)

        together = _side_by_side(racing, sources, target, guesses)
        assert [T.tobytes() for T, _ in together] == [T.tobytes() for T, _ in lone]
        assert [f for _, f in together] == [f for _, f in lone]
        assert len(target.pyramids) == 1 and len(next(iter(target.pyramids.values())).levels) == 4


def test_an_image_without_its_arrays_falls_back_to_open3ds_call(real_frames):
    a, b = real_frames[0], real_frames[2]
    bare = [OdometryImage(wrap(*f).open3d_rgbd(), f[2]) for f in (a, b)]
    out = register(bare[0], bare[1], np.eye(4))
    assert out.ok and not bare[0].pyramids
    ours = register(wrap(*a), wrap(*b), np.eye(4), subpixel=False)
    assert np.abs(out.T_source_target[:3, 3] - ours.T_source_target[:3, 3]).max() < 1e-3
