"""The vggt backend with a tiny random-weight VGGT on the CPU: shapes, tracks, determinism, bounded memory."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from scenevggt.config import PipelineConfig
from scenevggt.errors import ModelError
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.vggt_backend import VGGTGeometryBackend, build_vggt_backend
from scenevggt.model import VGGT, VGGTConfig
from scenevggt.pipeline.factory import build_pipeline
from scenevggt.testing.stress_init import stress_init_
from scenevggt.testing.toy_scene import toy_frames

TINY = dict(patch_embed="conv", embed_dim=64, depth=3, num_heads=2, camera_trunk_depth=1, camera_num_heads=2,
            dpt_features=16, dpt_out_channels=(8, 16, 32, 32), head_layers=(0, 1, 1, 2), track_features=16,
            track_hidden_size=32, track_dpt_out_channels=(8, 16, 32, 32))


def tiny_model(seed=0):
    torch.manual_seed(seed)
    return stress_init_(VGGT(VGGTConfig(**TINY)), seed=seed).eval()


@pytest.fixture(scope="module")
def frames():
    return list(toy_frames(13, 160, 120))


def test_backend_shapes_and_tracks(frames):
    backend = VGGTGeometryBackend(tiny_model())
    pred = backend.predict(frames[:4])
    assert pred.E_camera_world.shape == (4, 4, 4) and not pred.metric
    assert pred.depth.shape == (4, 120, 160) and pred.depth_conf.shape == (4, 120, 160)
    assert [(K.width, K.height) for K in pred.intrinsics] == [(160, 120)] * 4
    assert np.isfinite(pred.E_camera_world).all()
    query = np.array([[10.0, 20.0], [80.0, 60.0], [150.0, 100.0]])
    tr = pred.track(query)
    assert tr.points.shape == (4, 3, 2) and tr.visibility.shape == (4, 3) and tr.confidence.shape == (4, 3)
    assert np.isfinite(tr.points).all()
    empty = pred.track(np.zeros((0, 2)))
    assert empty.points.shape == (4, 0, 2)


def test_pipeline_runs_end_to_end_and_is_deterministic(frames):
    config = PipelineConfig(geometry=GeometryConfig(backend="vggt", block_size=5, keyframes=1))

    def once():
        pipeline = build_pipeline(config, model=tiny_model())
        results = [r for r in (pipeline.push(f) for f in frames) if r]
        results.append(pipeline.finish())
        return pipeline, results

    pipeline, a = once()
    _, b = once()
    assert [len(r.frames) for r in a] == [5, 5, 3]
    assert all(r.diagnostics["geometry.scale_from_sensor"] == 1.0 for r in a)  # toy frames carry depth
    for ra, rb in zip(a, b):
        assert ra.map_points.tobytes() == rb.map_points.tobytes()
        for pa, pb in zip(ra.frames, rb.frames):
            assert pa.T_world_camera_raw.tobytes() == pb.T_world_camera_raw.tobytes()
            assert np.isfinite(pa.T_world_camera_smoothed).all()
    # The model only ever sees one list: n + k frames; its cached tokens are one list's.
    assert max(r.diagnostics["block.list_frames"] for r in a) == 6
    assert pipeline.backend._cache is not None and pipeline.backend._cache[0].layers[-1].shape[1] == 4


def test_weights_are_required():
    with pytest.raises(ModelError, match="--weights"):
        build_vggt_backend(None, "cpu")
