"""Choosing a geometry backend from the configuration (imports heavy libraries only for the one chosen)."""

from __future__ import annotations

from scenevggt.config import PipelineConfig
from scenevggt.errors import ConfigError

from .backend import GeometryBackend


def build_backend(config: PipelineConfig, model=None) -> GeometryBackend:
    """`rgbd` or `vggt` per config.geometry.backend; `model` injects a ready VGGT (tests, benchmarks)."""
    name = config.geometry.backend
    if name == "rgbd":
        from .rgbd_backend import RGBDBackend

        return RGBDBackend(config.geometry)
    if name == "vggt":
        from .vggt_backend import build_vggt_backend

        return build_vggt_backend(config.geometry.weights, config.device, model=model)
    raise ConfigError(f"unknown geometry backend {name!r} (choose rgbd or vggt)")
