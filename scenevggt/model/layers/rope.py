"""2D rotary position embedding: half of each head's channels rotate with the patch row, half with the column.

Positions are integer (row, col) grid indices; the special (camera/register) tokens sit at (0, 0) and
patches at (row + 1, col + 1), so the specials never share a position with a patch.
"""

from __future__ import annotations

import torch
from torch import nn


def patch_positions(n: int, grid_h: int, grid_w: int, num_special: int, device: torch.device) -> torch.Tensor:
    """Integer (row, col) positions [n, num_special + grid_h*grid_w, 2] for a token sequence."""
    rows = torch.arange(grid_h, device=device).repeat_interleave(grid_w)
    cols = torch.arange(grid_w, device=device).repeat(grid_h)
    grid = torch.stack([rows, cols], dim=-1) + 1
    special = torch.zeros(num_special, 2, dtype=grid.dtype, device=device)
    return torch.cat([special, grid], dim=0).unsqueeze(0).expand(n, -1, -1)


class RoPE2D(nn.Module):
    """Rotates q or k [B, heads, N, D] by their token positions [B, N, 2]; D must be divisible by 4."""

    def __init__(self, base: float = 100.0) -> None:
        super().__init__()
        self.base = base
        self._tables: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}

    def _cos_sin(self, dim: int, length: int, device: torch.device,
                 dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
        key = (dim, length, device, dtype)
        table = self._tables.get(key)
        if table is None:
            inv_freq = 1.0 / (self.base ** (torch.arange(0, dim, 2, device=device).float() / dim))
            angle = torch.outer(torch.arange(length, device=device, dtype=inv_freq.dtype), inv_freq).to(dtype)
            angle = torch.cat([angle, angle], dim=-1)
            table = (angle.cos().to(dtype), angle.sin().to(dtype))
            self._tables[key] = table
        return table

    @staticmethod
    def _rotate_half(x: torch.Tensor) -> torch.Tensor:
        a, b = x.chunk(2, dim=-1)
        return torch.cat([-b, a], dim=-1)

    def _rotate_axis(self, x: torch.Tensor, pos: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
        c = cos[pos].unsqueeze(1)
        s = sin[pos].unsqueeze(1)
        return x * c + self._rotate_half(x) * s

    def forward(self, x: torch.Tensor, positions: torch.Tensor) -> torch.Tensor:
        half = x.shape[-1] // 2
        cos, sin = self._cos_sin(half, int(positions.max()) + 1, x.device, x.dtype)
        by_row, by_col = x.chunk(2, dim=-1)
        by_row = self._rotate_axis(by_row, positions[..., 0], cos, sin)
        by_col = self._rotate_axis(by_col, positions[..., 1], cos, sin)
        return torch.cat([by_row, by_col], dim=-1)
