"""Deterministic replay: an input MCAP through a `Pipeline`, outputs into a new MCAP (I/O lives here)."""

from .options import ReplayOptions, parse_time_bound
from .runner import ReplaySummary, replay

__all__ = ["ReplayOptions", "ReplaySummary", "parse_time_bound", "replay"]
