"""Keep big image buffers in the heap between frames instead of mapping fresh zeroed pages for each one.

Every frame allocates and frees a dozen 0.5-2 MB buffers (file bytes, decoded pixels, metres, serialized
messages, the chunk and its LZ4 output). glibc serves blocks that size with mmap, so each one costs page
faults and kernel zeroing, and gives it back on free; with two cores that was ~2 ms of CPU per RGB-D frame
(about 20% of a verified conversion). Raising the mmap threshold to 16 MB and the trim threshold to 64 MB
makes freed buffers reusable; memory stays bounded (at most the trim threshold of free memory per arena).
No-op where the C library is not glibc.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 16 * 1024 * 1024
TRIM_THRESHOLD = 64 * 1024 * 1024
_done = False


def reuse_large_buffers() -> bool:
    """Set the thresholds once per process; True if the C library took them."""
    global _done
    if _done or not sys.platform.startswith("linux"):
        return _done
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _done
