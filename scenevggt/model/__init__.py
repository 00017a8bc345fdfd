"""VGGT in PyTorch, checkpoint-compatible with the published VGGT-1B, plus loading, preprocessing,
lean inference and the adapter to the project's camera conventions."""

from .config import VGGTConfig
from .vggt import VGGT

__all__ = ["VGGT", "VGGTConfig"]
