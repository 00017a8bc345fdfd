"""Process-wide speed settings, applied explicitly by the commands that write big files (never at import).

Both only change how fast bytes are produced, never the bytes: mcap's CRC-32 from ISA-L, and glibc
thresholds that keep large image buffers in the heap between frames (converters.allocator).
"""

from __future__ import annotations

from dataclasses import dataclass

from converters.allocator import reuse_large_buffers
from data_schemas.fast_crc import use_fast_crc_in_mcap


@dataclass(frozen=True)
class RuntimeSettings:
    fast_crc: bool
    reused_buffers: bool


def apply_fast_io_settings() -> RuntimeSettings:
    """Idempotent; returns which settings took effect on this platform."""
    return RuntimeSettings(fast_crc=use_fast_crc_in_mcap(), reused_buffers=reuse_large_buffers())
