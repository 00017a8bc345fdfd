"""Building the pipeline a configuration describes (replay, live mode and the demo call this)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from scenevggt.config import PipelineConfig
from scenevggt.geometry.backend import GeometryBackend

from .interface import Pipeline

if TYPE_CHECKING:  # torch is imported only when a VGGT is built
    from scenevggt.model.vggt import VGGT


def build_pipeline(config: PipelineConfig, backend: GeometryBackend | None = None,
                   model: VGGT | None = None) -> Pipeline:
    """The SceneVGGT pipeline for `config`; `backend` / `model` inject a ready geometry backend or VGGT."""
    from .scenevggt_pipeline import SceneVGGTPipeline

    return SceneVGGTPipeline(config, backend=backend, model=model)
