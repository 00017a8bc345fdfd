"""The pipeline interface replay and live mode drive: frames in, per-block results out (no I/O)."""

from scenevggt.block_types import BlockGeometry, BlockResult, FramePose, TrackResult

from .interface import Pipeline

__all__ = ["BlockGeometry", "BlockResult", "FramePose", "Pipeline", "TrackResult"]
