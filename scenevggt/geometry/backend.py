"""The geometry backend interface: one list of frames in, depth / confidence / cameras / tracks out.

`ListPrediction` lives in `scenevggt.block_types` with the other data that crosses stages; it is
re-exported here because a backend author looks for it beside the interface.
"""

from __future__ import annotations

from typing import Protocol

from data_schemas.records import Frame
from scenevggt.block_types import ListPrediction


__all__ = ["GeometryBackend", "ListPrediction"]


class GeometryBackend(Protocol):
    name: str

    def predict(self, frames: list[Frame]) -> ListPrediction:
        """Geometry of one list (previous keyframes first, then the block)."""
