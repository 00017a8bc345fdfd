"""Geometry-stage settings (blocks, keyframes, backend, scale, alignment, smoothing, map)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class GeometryConfig:
    block_size: int = 10  # n: frames per block
    keyframes: int = 1  # k: keyframes carried from one block to the next
    backend: str = "rgbd"  # "rgbd" (CPU, sensor depth) or "vggt"
    weights: str | None = None  # vggt: local .safetensors/.pt or a hub id
