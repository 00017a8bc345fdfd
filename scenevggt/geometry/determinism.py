"""Bit-exact Open3D calls: its TBB reductions sum in a thread-dependent order, so run them on one thread."""

from __future__ import annotations

import contextlib
from typing import Iterator


@contextlib.contextmanager
def open3d_single_thread() -> Iterator[None]:
    """Limit Open3D to one thread for the duration (odometry, voxel means), then lift the limit again."""
    import open3d as o3d

    o3d.utility.set_max_threads(1)
    try:
        yield
    finally:
        o3d.utility.set_max_threads(0)
