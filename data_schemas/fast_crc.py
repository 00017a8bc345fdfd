"""ISA-L's CRC-32 for the mcap library's reader and writer (same values as zlib's, ~5x faster: PCLMUL).

With CRCs on, the library CRCs every chunk it writes or reads; on large images zlib's CRC was ~1 ms of
~10 ms per RGB-D frame. Everything else the library takes from `zlib` stays the real zlib module.
A process-wide setting, so nothing here runs at import: the CLI applies it (`scenevggt.runtime`), and
library users may call `use_fast_crc_in_mcap()`. Files and checks are the same either way.
"""

from __future__ import annotations

import zlib
from types import ModuleType
from typing import Any, Callable


class _ZlibWithFastCrc:
    """`zlib` as an mcap module sees it, with a faster `crc32`."""

    def __init__(self, crc32: Callable[..., int]) -> None:
        self.crc32 = crc32

    def __getattr__(self, name: str) -> Any:
        return getattr(zlib, name)


def use_fast_crc(module: ModuleType) -> bool:
    """Give `module` (mcap.writer, mcap.stream_reader) the fast CRC, if ISA-L is installed and agrees.

    Idempotent; True when the module uses it.
    """
    if isinstance(getattr(module, "zlib", None), _ZlibWithFastCrc):
        return True
    try:
        from isal.isal_zlib import crc32
    except ImportError:  # optional: without it the library's zlib.crc32 is used, same values
        return False
    probe = b"scenevggt" * 1000
    if getattr(module, "zlib", None) is zlib and crc32(probe, 7) == zlib.crc32(probe, 7):
        # setattr: `module` is any module, so its static type does not know the `zlib` it holds
        setattr(module, "zlib", _ZlibWithFastCrc(crc32))  # noqa: B010
        return True
    return False


def use_fast_crc_in_mcap() -> bool:
    """The fast CRC for mcap's writer and its (CRC-checking) stream reader."""
    import mcap.stream_reader
    import mcap.writer

    return use_fast_crc(mcap.writer) & use_fast_crc(mcap.stream_reader)
