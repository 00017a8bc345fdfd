"""Recorder errors: each one ends a recording (or refuses to start one) with a one-line message."""

from data_schemas.errors import ScenevggtError


class SourceError(ScenevggtError):
    """A capture source cannot be opened, or failed mid-stream (device gone, stream lost)."""


class CalibrationError(ScenevggtError):
    """A calibration file is missing, unreadable, or does not describe a pinhole camera."""


class RecoveryError(ScenevggtError):
    """A broken MCAP has nothing recoverable (not MCAP at all, or no complete chunk)."""
