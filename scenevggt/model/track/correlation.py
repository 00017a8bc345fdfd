"""Multi-scale correlation lookup between track features and every frame's feature map.

Correlation volumes are built one pyramid level at a time, sampled in a (2r+1)^2 window around each
track's current position, and dropped, so memory stays O(tracks x window) rather than O(tracks x pixels).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from .sampling import bilinear_sample


class CorrelationPyramid:
    def __init__(self, fmaps: torch.Tensor, levels: int = 7, radius: int = 4) -> None:
        """fmaps [B,S,C,H,W]; each further level is a 2x average pooling of the previous one."""
        self.radius = radius
        self.pyramid = [fmaps]
        current = fmaps
        for _ in range(levels - 1):
            b, s, c, h, w = current.shape
            pooled = F.avg_pool2d(current.reshape(b * s, c, h, w), kernel_size=2, stride=2)
            current = pooled.reshape(b, s, c, *pooled.shape[-2:])
            self.pyramid.append(current)
        steps = torch.linspace(-radius, radius, 2 * radius + 1, device=fmaps.device, dtype=fmaps.dtype)
        # Window offsets; channel 0 varies along the window's first axis and is added to x (upstream layout).
        self.window = torch.stack(torch.meshgrid(steps, steps, indexing="ij"), dim=-1)

    def sample(self, targets: torch.Tensor, coords: torch.Tensor) -> torch.Tensor:
        """targets [B,S,N,C], coords [B,S,N,2] (level-0 pixels) -> [B,S,N,levels*(2r+1)^2]."""
        b, s, n, _ = targets.shape
        side = 2 * self.radius + 1
        window = self.window.to(device=coords.device, dtype=coords.dtype).view(1, side, side, 2)
        out = []
        for level, fmaps in enumerate(self.pyramid):
            _, _, c, h, w = fmaps.shape
            corr = torch.matmul(targets, fmaps.view(b, s, c, h * w)) / math.sqrt(c)
            centres = coords.reshape(b * s * n, 1, 1, 2) / (2 ** level)
            sampled = bilinear_sample(corr.reshape(b * s * n, 1, h, w), centres + window, padding_mode="zeros")
            out.append(sampled.view(b, s, n, -1))
        return torch.cat(out, dim=-1).contiguous()
