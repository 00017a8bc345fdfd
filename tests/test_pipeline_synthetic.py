"""The whole geometry pipeline on the synthetic scene: ATE, monocular scale, partial blocks, map bounds."""

from __future__ import annotations

import numpy as np
import pytest

from converters.synthetic.config import SynthConfig
from converters.synthetic.generate import SyntheticScene
from data_schemas.records import Frame
from scenevggt.config import PipelineConfig
from scenevggt.errors import PipelineError
from scenevggt.block_types import ListPrediction
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.rgbd_backend import RGBDBackend
from scenevggt.pipeline.factory import build_pipeline

N_FRAMES = 75  # 7 full blocks and a partial one of 5
FIRST = 40  # of the default 300-frame story: walking, then the turn away from the chairs speeds up


def synthetic_frames(config: SynthConfig, first: int, count: int) -> list[Frame]:
    scene = SyntheticScene(config)
    frames = []
    for i in range(first, first + count):
        v = scene.view(i)
        frames.append(Frame(index=i, timestamp_ns=v.timestamp_ns, rgb=v.rgb, intrinsics=scene.intrinsics,
                            depth=v.depth, depth_intrinsics=scene.depth_intrinsics, depth_timestamp_ns=v.timestamp_ns,
                            gt_T_world_camera=v.T_world_camera))
    return frames


@pytest.fixture(scope="module")
def synth_frames():
    return synthetic_frames(SynthConfig(width=320, height=240), FIRST, N_FRAMES)


def run(pipeline, frames):
    results = [r for r in (pipeline.push(f) for f in frames) if r is not None]
    last = pipeline.finish()
    if last is not None:
        results.append(last)
    return results


def umeyama(P, Q, with_scale=False):
    """Q ~ s R P + t (least squares); returns (s, R, t)."""
    mp, mq = P.mean(0), Q.mean(0)
    U, D, Vt = np.linalg.svd((Q - mq).T @ (P - mp) / len(P))
    S = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    R = U @ S @ Vt
    s = np.trace(np.diag(D) @ S) / ((P - mp) ** 2).sum(1).mean() if with_scale else 1.0
    return s, R, mq - s * R @ mp


def ate(P, Q, with_scale=False):
    s, R, t = umeyama(P, Q, with_scale)
    return float(np.sqrt((((s * P @ R.T + t) - Q) ** 2).sum(1).mean()))


def positions(results, kind="raw"):
    return np.array([getattr(p, f"T_world_camera_{kind}")[:3, 3] for r in results for p in r.frames])


def test_rgbd_pipeline_ate_on_the_synthetic_scene(synth_frames):
    results = run(build_pipeline(PipelineConfig()), synth_frames)
    assert [len(r.frames) for r in results] == [10] * 7 + [5]  # the partial last block is processed
    assert [p.frame_index for r in results for p in r.frames] == list(range(FIRST, FIRST + N_FRAMES))
    assert all(r.timestamp_ns == r.frames[-1].timestamp_ns for r in results)
    gt = np.array([f.gt_T_world_camera[:3, 3] for f in synth_frames])
    assert ate(np.repeat(gt[:1], len(gt), 0), gt) > 0.03  # the bound has power: a static estimate scores 54 mm
    raw, smoothed = ate(positions(results), gt), ate(positions(results, "smoothed"), gt)
    assert raw < 0.01 and smoothed < 0.01, (raw, smoothed)  # measured 4.0 mm and 3.6 mm
    for r in results:
        np.testing.assert_array_equal(r.ego_T_world_camera, r.frames[-1].T_world_camera_raw)
        assert r.map_points.dtype == np.float32 and r.map_colors.dtype == np.uint8
        assert len(r.map_points) == len(r.map_colors)
        for key in ("geometry.backend_s", "map.update_s", "block.total_s", "memory.peak_rss_mb"):
            assert key in r.diagnostics
    assert len(results[0].map_points) > 1000


def test_same_input_same_output(synth_frames):
    a = run(build_pipeline(PipelineConfig()), synth_frames[:25])
    b = run(build_pipeline(PipelineConfig()), synth_frames[:25])
    for ra, rb in zip(a, b):
        assert ra.map_points.tobytes() == rb.map_points.tobytes()
        for pa, pb in zip(ra.frames, rb.frames):
            assert pa.T_world_camera_raw.tobytes() == pb.T_world_camera_raw.tobytes()
            assert pa.T_world_camera_smoothed.tobytes() == pb.T_world_camera_smoothed.tobytes()


class ArbitraryScaleBackend:
    """The rgbd backend's geometry in a random scale per list, as VGGT would give it without sensor depth."""

    name = "arbitrary-scale"

    def __init__(self, config, seed=0):
        self.inner = RGBDBackend(config)
        self.rng = np.random.default_rng(seed)
        self.planted: list[float] = []

    def predict(self, frames):
        p = self.inner.predict(frames)
        s = float(self.rng.uniform(0.2, 5.0))
        self.planted.append(s)
        E = p.E_camera_world.copy()
        E[:, :3, 3] *= s
        return ListPrediction(E, p.depth * np.float32(s), p.depth_conf, p.intrinsics, False, p.track, p.timings)


def test_monocular_mode_keeps_one_scale_across_blocks(synth_frames):
    geometry = GeometryConfig(scale_source="keyframes", keyframes=2)
    config = PipelineConfig(geometry=geometry)
    backend = ArbitraryScaleBackend(geometry)
    results = run(build_pipeline(config, backend=backend), synth_frames)
    assert all(r.diagnostics["geometry.scale_from_keyframes"] == 1.0 for r in results)
    # The list's world scale relative to the metric truth: planted (backend) scale x the applied correction.
    effective = np.array([p * r.diagnostics["geometry.scale"] for p, r in zip(backend.planted, results)])
    assert np.ptp(backend.planted) > 1.0  # the backend really changes scale from list to list
    drift = np.abs(effective / effective[0] - 1).max()
    assert drift < 1e-6, effective  # measured 1.7e-7 (float32 rounding); uncorrected it would be > 1
    est = positions(results)
    gt = np.array([f.gt_T_world_camera[:3, 3] for f in synth_frames])
    s_all, _, _ = umeyama(est, gt, with_scale=True)
    assert s_all == pytest.approx(1 / effective[0], rel=0.05)  # measured 2.9 % off (keyframe tracker; 0.4 % before)
    assert ate(est, gt, with_scale=True) < 0.01  # measured 4.6 mm


def test_frames_out_of_time_order_are_rejected(synth_frames):
    pipeline = build_pipeline(PipelineConfig())
    pipeline.push(synth_frames[1])
    with pytest.raises(PipelineError, match="time order"):
        pipeline.push(synth_frames[0])


def test_short_stream_is_one_partial_block(synth_frames):
    pipeline = build_pipeline(PipelineConfig())
    assert all(pipeline.push(f) is None for f in synth_frames[:4])
    result = pipeline.finish()
    assert result is not None and len(result.frames) == 4 and result.block_index == 0
    assert pipeline.finish() is None


def test_rgbd_tracks_through_a_fast_turn():
    """The 100-frame story turns at ~150 deg/s (5 deg a frame at 30 Hz) around frames 25-40.

    The first frames of a block follow a keyframe that is not their neighbour; without a velocity from the
    previous list their guess starts degrees off and odometry settled in a false minimum (pose jumps ~0.2-0.6 m).
    """
    frames = synthetic_frames(SynthConfig(width=320, height=240, frames=100), 20, 40)
    pipeline = build_pipeline(PipelineConfig())
    results = run(pipeline, frames)
    gt = np.array([f.gt_T_world_camera for f in frames])
    turned = np.degrees(np.arccos(np.clip((np.trace(gt[0, :3, :3].T @ gt[-1, :3, :3]) - 1) / 2, -1, 1)))
    assert turned > 45  # a real turn, not a walk
    assert ate(positions(results), gt[:, :3, 3]) < 0.003  # measured 0.98 mm (a static estimate: 66 mm)
    assert results[-1].diagnostics["geometry.odometry_failures"] == 0
