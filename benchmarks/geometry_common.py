"""Shared by the geometry benchmarks: synthetic frames in memory, running a pipeline, ATE (Umeyama)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

from converters.synthetic.config import SynthConfig
from converters.synthetic.generate import SyntheticScene
from data_schemas.records import Frame


def synthetic_frames(config: SynthConfig, with_instances: bool = False):
    """Yield the scene's frames one at a time (rendering is not what the geometry benchmarks time)."""
    scene = SyntheticScene(config)
    for i in range(config.frames):
        v = scene.view(i)
        yield Frame(index=i, timestamp_ns=v.timestamp_ns, rgb=v.rgb, intrinsics=scene.intrinsics, depth=v.depth,
                    depth_intrinsics=scene.depth_intrinsics, depth_timestamp_ns=v.timestamp_ns,
                    gt_T_world_camera=v.T_world_camera,
                    instance_ids=v.instance_ids if with_instances else None,
                    instance_classes={k: scene.world.objects[k].class_name for k in v.state.placements()}
                    if with_instances else None)


def ate_rmse(estimate: np.ndarray, reference: np.ndarray, with_scale: bool = False) -> float:
    """RMSE after the least-squares SE(3) (or Sim(3)) alignment of positions (Umeyama 1991)."""
    from scenevggt.eval.alignment import align_positions

    a = align_positions(estimate, reference, "sim3" if with_scale else "se3")
    aligned = a.apply(estimate)
    return float(np.sqrt(((aligned - reference) ** 2).sum(1).mean()))
