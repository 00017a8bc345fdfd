"""RefineNet-style fusion blocks of the DPT decoder (coarse-to-fine merging of four feature levels)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class ResidualConvUnit(nn.Module):
    """relu(x) + conv2(relu(conv1(relu(x)))).

    The skip adds the *rectified* input: upstream applies an in-place ReLU to the input first, and
    checkpoints were trained that way.
    """

    def __init__(self, features: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(features, features, kernel_size=3, padding=1)
        self.conv2 = nn.Conv2d(features, features, kernel_size=3, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.relu(x)
        return self.conv2(F.relu(self.conv1(x))) + x


class FusionBlock(nn.Module):
    """Adds a refined skip feature (if any), refines, upsamples bilinearly, then a 1x1 conv."""

    def __init__(self, features: int, has_skip: bool = True) -> None:
        super().__init__()
        self.out_conv = nn.Conv2d(features, features, kernel_size=1)
        if has_skip:
            self.resConfUnit1 = ResidualConvUnit(features)
        self.has_skip = has_skip
        self.resConfUnit2 = ResidualConvUnit(features)

    def forward(self, x: torch.Tensor, skip: torch.Tensor | None = None,
                size: tuple[int, int] | None = None) -> torch.Tensor:
        if self.has_skip:
            x = x + self.resConfUnit1(skip)
        x = self.resConfUnit2(x)
        if size is None:
            size = (int(x.shape[-2] * 2), int(x.shape[-1] * 2))
        x = resize_bilinear(x, size)
        return self.out_conv(x)


def resize_bilinear(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear resize with align_corners=True, split over the batch when the output is huge
    (interpolate kernels index with 32-bit ints)."""
    limit = 1610612736
    elements = size[0] * size[1] * x.shape[0] * x.shape[1]
    if elements > limit:
        parts = torch.chunk(x, elements // limit + 1, dim=0)
        return torch.cat([F.interpolate(p, size=size, mode="bilinear", align_corners=True) for p in parts]).contiguous()
    return F.interpolate(x, size=size, mode="bilinear", align_corners=True)
