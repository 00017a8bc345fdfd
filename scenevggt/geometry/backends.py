"""Choosing a geometry backend from the configuration (imports heavy libraries only for the one chosen)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from scenevggt.errors import ConfigError

from .backend import GeometryBackend
from .config import GeometryConfig

if TYPE_CHECKING:  # torch is imported only when a VGGT is built
    from scenevggt.model.vggt import VGGT


def build_backend(config: GeometryConfig, device: str, model: VGGT | None = None) -> GeometryBackend:
    """`rgbd` or `vggt` per config.backend on `device`; `model` injects a ready VGGT (tests, benchmarks)."""
    name = config.backend
    if name == "rgbd":
        from .rgbd_backend import RGBDBackend

        return RGBDBackend(config)
    if name == "vggt":
        from .vggt_backend import build_vggt_backend

        return build_vggt_backend(config.weights, device, model=model)
    raise ConfigError(f"unknown geometry backend {name!r} (choose rgbd or vggt)")
