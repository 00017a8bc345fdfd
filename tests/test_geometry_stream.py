"""The streaming geometry stage with a planted backend: blocks composed correctly, scale, keyframes."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.block_types import ListPrediction, TrackResult
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.stream import GeometryStream

K = CameraIntrinsics(160, 120, 120.0, 120.0, 79.5, 59.5)


def trajectory(n, seed=0):
    rng = np.random.default_rng(seed)
    T = np.repeat(np.eye(4)[None], n, 0)
    for i in range(1, n):
        step = np.eye(4)
        step[:3, :3] = cv2.Rodrigues(rng.normal(0, 0.03, 3))[0]
        step[:3, 3] = rng.normal(0, 0.02, 3) + [0.01, 0, 0]
        T[i] = T[i - 1] @ step
    return T


def make_frames(n, seed=0, with_depth=True):
    T = trajectory(n, seed)
    rng = np.random.default_rng(seed + 10)
    frames = []
    for i in range(n):
        rgb = rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)
        if i % 3 == 0:
            rgb = cv2.GaussianBlur(rgb, (9, 9), 3)  # blurred: few ORB features, never a keyframe
        depth = np.full((120, 160), 1.5 + 0.1 * np.sin(i), np.float32) if with_depth else None
        frames.append(Frame(index=i, timestamp_ns=1000 + i * 33_000_000, rgb=rgb, intrinsics=K, depth=depth,
                            depth_intrinsics=K if with_depth else None, gt_T_world_camera=T[i]))
    return frames


class PlantedBackend:
    """Exact relative poses, but depth and translations in an arbitrary scale per list (like VGGT)."""

    name = "planted"

    def __init__(self, seed=0, scales=None):
        self.rng = np.random.default_rng(seed)
        self.scales = list(scales or [])
        self.used = []

    def predict(self, frames):
        s = self.scales.pop(0) if self.scales else float(self.rng.uniform(0.3, 3.0))
        self.used.append(s)
        G = np.stack([f.gt_T_world_camera for f in frames])
        T_list = np.linalg.inv(G[0]) @ G
        T_list[:, :3, 3] /= s
        depth = np.stack([np.full((120, 160), 1.5 + 0.1 * np.sin(f.index), np.float32) / s for f in frames])
        S = len(frames)
        return ListPrediction(np.linalg.inv(T_list), depth, np.full(depth.shape, 3.0, np.float32), [K] * S, False,
                              lambda q: TrackResult(np.zeros((S, len(q), 2), np.float32), np.zeros((S, len(q))),
                                                    np.zeros((S, len(q)))), {})


def run(config, frames, backend):
    stream = GeometryStream(config, backend)
    outs = []
    n = config.block_size
    for b, start in enumerate(range(0, len(frames), n)):
        outs.append(stream.process(b, frames[start:start + n]))
    return stream, outs


def block_poses(outs, kind="raw"):
    return np.concatenate([getattr(o.geometry, f"T_world_camera_{kind}")[o.geometry.num_keyframes:] for o in outs])


@pytest.mark.parametrize("alignment", ["reference", "robust"])
@pytest.mark.parametrize("k", [1, 3])
def test_blocks_composed_exactly_with_sensor_scale(alignment, k):
    frames = make_frames(35)
    cfg = GeometryConfig(block_size=10, keyframes=k, alignment=alignment, smoothing=False)
    backend = PlantedBackend()
    _, outs = run(cfg, frames, backend)
    G = np.stack([f.gt_T_world_camera for f in frames])
    np.testing.assert_allclose(block_poses(outs), np.linalg.inv(G[0]) @ G, atol=1e-9)
    assert [o.scale for o in outs] == pytest.approx(backend.used, rel=1e-6)  # depth / s * s
    assert [len(o.geometry.frames) for o in outs] == [10, 10 + k, 10 + k, 5 + k]  # partial last block too
    assert all(o.scale_source == "sensor" for o in outs)


def test_first_block_untouched():
    frames = make_frames(10)
    backend = PlantedBackend(scales=[1.0])
    _, outs = run(GeometryConfig(smoothing=False), frames, backend)
    G = np.stack([f.gt_T_world_camera for f in frames])
    np.testing.assert_allclose(outs[0].geometry.T_world_camera_raw, np.linalg.inv(G[0]) @ G, atol=1e-12)


def test_smoothed_anchor_is_the_next_lists_reference():
    frames = make_frames(30)
    cfg = GeometryConfig(keyframes=1, anchor_pose="smoothed")
    stream, outs = run(cfg, frames, PlantedBackend())
    for prev, cur in zip(outs, outs[1:]):
        g = cur.geometry
        kf_index = g.frames[0].index
        in_prev = [f.index for f in prev.geometry.frames].index(kf_index)
        # Paper: E_ref^current Delta = E_ref, with E_ref the keyframe's smoothed pose of its own block.
        np.testing.assert_allclose(g.T_world_camera_raw[0], prev.geometry.T_world_camera_smoothed[in_prev], atol=1e-9)
        np.testing.assert_allclose(g.T_world_camera_smoothed[0], prev.geometry.T_world_camera_smoothed[in_prev])


def test_keyframes_are_the_sharpest_frames():
    frames = make_frames(20)
    stream, outs = run(GeometryConfig(keyframes=3), frames, PlantedBackend())
    kept = [kf.frame.index for kf in stream.memory]
    assert len(kept) == 3 and all(i % 3 != 0 for i in kept) and all(10 <= i < 20 for i in kept)
    _, outs = run(GeometryConfig(keyframe_strategy="previous_block"), frames, PlantedBackend())
    assert [f.index for f in outs[1].geometry.frames[:10]] == list(range(10))


def test_monocular_scale_chained_through_keyframes():
    frames = make_frames(40, with_depth=False)
    backend = PlantedBackend(seed=5)
    _, outs = run(GeometryConfig(keyframes=2, smoothing=False), frames, backend)
    assert all(o.scale_source == "keyframes" for o in outs)
    G = np.stack([f.gt_T_world_camera for f in frames])
    gt = np.linalg.inv(G[0]) @ G
    est = block_poses(outs)
    # One global (arbitrary) scale: the first list's; every later list is brought to it exactly.
    s0 = backend.used[0]
    np.testing.assert_allclose(est[:, :3, 3] * s0, gt[:, :3, 3], atol=1e-6)  # float32 depth ratios
    np.testing.assert_allclose(est[:, :3, :3], gt[:, :3, :3], atol=1e-9)


def test_list_without_usable_sensor_depth_keeps_the_sequence_scale():
    frames = make_frames(30)
    for f in frames[10:]:  # list 1 still has block 0's keyframe with depth; list 2 has none
        f.depth = np.full(f.depth.shape, 50.0, np.float32)  # beyond depth_far everywhere: nothing to fit
    backend = PlantedBackend(seed=2)
    _, outs = run(GeometryConfig(smoothing=False), frames, backend)
    assert [o.scale_source for o in outs] == ["sensor", "sensor", "keyframes"]
    G = np.stack([f.gt_T_world_camera for f in frames])
    np.testing.assert_allclose(block_poses(outs)[:, :3, 3], (np.linalg.inv(G[0]) @ G)[:, :3, 3], atol=1e-6)
