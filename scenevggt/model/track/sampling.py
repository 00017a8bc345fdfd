"""Bilinear feature sampling in pixel coordinates and the sinusoidal embeddings the tracker uses."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def bilinear_sample(fmap: torch.Tensor, coords: torch.Tensor, padding_mode: str = "border") -> torch.Tensor:
    """grid_sample with pixel coordinates: fmap [B,C,H,W], coords [B,h,w,2] (x, y), 0 = first pixel centre.

    The coordinates are converted in fmap's dtype, as upstream does (this matters under autocast).
    """
    coords = coords.detach().to(device=fmap.device, dtype=fmap.dtype)
    height, width = fmap.shape[2:]
    scale = torch.tensor([2 / max(width - 1, 1), 2 / max(height - 1, 1)], device=coords.device, dtype=coords.dtype)
    grid = coords * scale - 1
    return F.grid_sample(fmap, grid, align_corners=True, padding_mode=padding_mode)


def sample_points(fmap: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """fmap [B,C,H,W] at points [B,R,2] -> [B,R,C]."""
    b = fmap.shape[0]
    feats = bilinear_sample(fmap, points.unsqueeze(2))  # B, C, R, 1
    return feats.permute(0, 2, 1, 3).reshape(b, -1, feats.shape[1] * feats.shape[3])


def _sincos_table(dim: int, pos: torch.Tensor) -> torch.Tensor:
    """[M] -> [M, dim]: sin then cos at frequencies 1/10000^(2k/dim), computed in float64."""
    omega = torch.arange(dim // 2, dtype=torch.float64) / (dim / 2.0)
    omega = 1.0 / 10000 ** omega
    angle = torch.outer(pos.reshape(-1).to(torch.float64), omega)
    return torch.cat([angle.sin(), angle.cos()], dim=1).float()


def grid_sincos_embedding(dim: int, height: int, width: int) -> torch.Tensor:
    """[1, dim, height, width]: first half encodes the column (x), second half the row (y)."""
    xs = torch.arange(width, dtype=torch.float32).repeat(height)
    ys = torch.arange(height, dtype=torch.float32).repeat_interleave(width)
    emb = torch.cat([_sincos_table(dim // 2, xs), _sincos_table(dim // 2, ys)], dim=1)
    return emb.reshape(1, height, width, dim).permute(0, 3, 1, 2)


def flow_embedding(xy: torch.Tensor, channels: int) -> torch.Tensor:
    """[B,N,2] displacements -> [B,N,2*channels]: interleaved sin/cos of x, then of y."""
    b, n, _ = xy.shape
    freq = (torch.arange(0, channels, 2, device=xy.device, dtype=torch.float32) * (1000.0 / channels))
    freq = freq.reshape(1, 1, channels // 2)
    parts = []
    for axis in (0, 1):
        phase = xy[:, :, axis:axis + 1] * freq
        pe = torch.zeros(b, n, channels, device=xy.device, dtype=torch.float32)
        pe[:, :, 0::2] = torch.sin(phase)
        pe[:, :, 1::2] = torch.cos(phase)
        parts.append(pe)
    return torch.cat(parts, dim=2)
