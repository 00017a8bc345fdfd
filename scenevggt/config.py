"""The full pipeline configuration: one dataclass tree, loadable from TOML and flags, written into outputs."""

from __future__ import annotations

from dataclasses import dataclass, field

from scenevggt.geometry.config import GeometryConfig
from scenevggt.semantics.config import SemanticsConfig


@dataclass
class PipelineConfig:
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    semantics: SemanticsConfig = field(default_factory=SemanticsConfig)
    seed: int = 0
    threads: int = 2
    device: str = "cpu"  # "cpu", "cuda", "cuda:N"
