"""Transformer building blocks shared by the aggregator and the heads."""

from .attention import Attention
from .block import Block
from .layer_scale import LayerScale
from .mlp import Mlp
from .patch_embed import PatchEmbed
from .rope import RoPE2D, patch_positions

__all__ = ["Attention", "Block", "LayerScale", "Mlp", "PatchEmbed", "RoPE2D", "patch_positions"]
