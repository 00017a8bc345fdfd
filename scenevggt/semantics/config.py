"""Semantic-stage settings (segmenter, tracking, re-identification, object memory)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SemanticsConfig:
    segmenter: str = "none"  # "none", "recorded" (masks from the recording) or "yolo"
