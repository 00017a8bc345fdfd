"""Plain convolutional patch embedding: one stride-p convolution, tokens in raster order."""

from __future__ import annotations

import torch
from torch import nn


class PatchEmbed(nn.Module):
    def __init__(self, patch_size: int, embed_dim: int, in_chans: int = 3) -> None:
        super().__init__()
        self.patch_size = patch_size
        self.proj = nn.Conv2d(in_chans, embed_dim, kernel_size=patch_size, stride=patch_size)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """[N,3,H,W] -> [N, (H/p)*(W/p), C]."""
        return self.proj(images).flatten(2).transpose(1, 2)
