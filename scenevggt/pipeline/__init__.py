"""The pipeline interface replay and live mode drive: frames in, per-block results out (no I/O)."""

from .block import BlockGeometry, TrackResult
from .interface import Pipeline
from .results import BlockResult, FramePose

__all__ = ["BlockGeometry", "BlockResult", "FramePose", "Pipeline", "TrackResult"]
