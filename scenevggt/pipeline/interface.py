"""The contract between drivers (replay, live) and the pipeline."""

from __future__ import annotations

from typing import Protocol

from data_schemas.records import Frame

from scenevggt.block_types import BlockResult


class Pipeline(Protocol):
    """Frames go in one at a time in time order; a result comes out whenever a block completes.

    Optional, looked up with getattr: `prefetch(frame)`, which a driver that reads ahead calls for each frame,
    in push order, before pushing it (the pipeline may start on it), and `close()`, called once the run ends.
    """

    def push(self, frame: Frame) -> BlockResult | None:
        """Feed one frame; returns the block's result when this frame completed a block."""

    def finish(self) -> BlockResult | None:
        """End of stream: process the trailing partial block, if any."""
