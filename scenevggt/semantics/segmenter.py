"""The segmenter interface: a frame in, its instance masks (class + score) out."""

from __future__ import annotations

from typing import Protocol

from data_schemas.records import Frame
from scenevggt.errors import ConfigError

from .config import SemanticsConfig
from .masks import InstanceMask


class Segmenter(Protocol):
    name: str

    def segment(self, frame: Frame) -> list[InstanceMask]:
        """Instance masks at the frame's colour resolution."""


def build_segmenter(config: SemanticsConfig) -> Segmenter | None:
    """The configured segmenter; None for "none" (the semantic stage then does nothing)."""
    if config.segmenter == "none":
        return None
    if config.segmenter == "recorded":
        from .recorded import RecordedSegmenter

        return RecordedSegmenter(classes=config.classes)
    if config.segmenter == "yolo":
        from .yolo import YoloSegmenter

        return YoloSegmenter(config)
    raise ConfigError(f"semantics: unknown segmenter {config.segmenter!r}")
