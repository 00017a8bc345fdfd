"""Bit-exact Open3D calls: its TBB reductions sum in a thread-dependent order, so run them on one thread."""

from __future__ import annotations

import contextlib
import threading
from typing import Iterator

_lock = threading.Lock()
_active = 0  # calls inside the context now, on any Python thread


@contextlib.contextmanager
def open3d_single_thread() -> Iterator[None]:
    """Limit Open3D to one thread for the duration (odometry, pose-graph information), then lift the limit again.

    The limit is process-wide: with several Python threads inside at once (registrations run side by side,
    each on its own thread), it is lifted only when the last one leaves, so none of them ever runs wider.
    """
    import open3d as o3d

    global _active
    with _lock:
        if _active == 0:
            o3d.utility.set_max_threads(1)
        _active += 1
    try:
        yield
    finally:
        with _lock:
            _active -= 1
            if _active == 0:
                o3d.utility.set_max_threads(0)
