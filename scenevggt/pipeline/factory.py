"""Building the pipeline a configuration describes (replay, live mode and the demo call this)."""

from __future__ import annotations

from scenevggt.config import PipelineConfig

from .interface import Pipeline


def build_pipeline(config: PipelineConfig, backend=None, model=None) -> Pipeline:
    """The SceneVGGT pipeline for `config`; `backend` / `model` inject a ready geometry backend or VGGT."""
    from .scenevggt_pipeline import SceneVGGTPipeline

    return SceneVGGTPipeline(config, backend=backend, model=model)
