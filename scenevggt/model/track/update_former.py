"""Transformer that predicts track updates: attention over time per track, and across tracks per frame.

Cross-track attention goes through a small set of learned virtual tracks (tracks -> virtual,
virtual self-attention, virtual -> tracks), so its cost is linear in the number of tracks.
Note the blocks add the attention output to the *normalised* input (upstream layout).
"""

from __future__ import annotations

import torch
from torch import nn

from ..layers import Mlp


class SelfAttnBlock(nn.Module):
    def __init__(self, hidden: int, num_heads: int, mlp_ratio: float = 4.0) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(hidden)
        self.norm2 = nn.LayerNorm(hidden)
        self.attn = nn.MultiheadAttention(embed_dim=hidden, num_heads=num_heads, batch_first=True)
        self.mlp = Mlp(hidden, int(hidden * mlp_ratio))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.norm1(x)
        x = x + self.attn(x, x, x)[0]
        return x + self.mlp(self.norm2(x))


class CrossAttnBlock(nn.Module):
    def __init__(self, hidden: int, num_heads: int, mlp_ratio: float = 4.0) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(hidden)
        self.norm_context = nn.LayerNorm(hidden)
        self.norm2 = nn.LayerNorm(hidden)
        self.cross_attn = nn.MultiheadAttention(embed_dim=hidden, num_heads=num_heads, batch_first=True)
        self.mlp = Mlp(hidden, int(hidden * mlp_ratio))

    def forward(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        x = self.norm1(x)
        context = self.norm_context(context)
        x = x + self.cross_attn(x, context, context, attn_mask=None)[0]
        return x + self.mlp(self.norm2(x))


class UpdateFormer(nn.Module):
    def __init__(self, input_dim: int, hidden: int, output_dim: int, depth: int = 6, num_heads: int = 8,
                 num_virtual: int = 64, mlp_ratio: float = 4.0) -> None:
        super().__init__()
        self.num_virtual = num_virtual
        self.input_norm = nn.LayerNorm(input_dim)
        self.input_transform = nn.Linear(input_dim, hidden)
        self.output_norm = nn.LayerNorm(hidden)
        self.flow_head = nn.Linear(hidden, output_dim)
        # Name (sic) as in the published checkpoint.
        self.virual_tracks = nn.Parameter(torch.randn(1, num_virtual, 1, hidden))
        self.time_blocks = nn.ModuleList([SelfAttnBlock(hidden, num_heads, mlp_ratio) for _ in range(depth)])
        self.space_virtual_blocks = nn.ModuleList([SelfAttnBlock(hidden, num_heads, mlp_ratio) for _ in range(depth)])
        self.space_point2virtual_blocks = nn.ModuleList(
            [CrossAttnBlock(hidden, num_heads, mlp_ratio) for _ in range(depth)])
        self.space_virtual2point_blocks = nn.ModuleList(
            [CrossAttnBlock(hidden, num_heads, mlp_ratio) for _ in range(depth)])
        for m in self.modules():
            if isinstance(m, nn.Linear):
                nn.init.xavier_uniform_(m.weight)
                nn.init.zeros_(m.bias)
        nn.init.trunc_normal_(self.flow_head.weight, std=0.001)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x [B, N tracks, T frames, input_dim] -> [B, N, T, output_dim]."""
        init = self.input_transform(self.input_norm(x))
        b, n_real, t, c = init.shape
        tokens = torch.cat([init, self.virual_tracks.repeat(b, 1, t, 1)], dim=1)
        n = tokens.shape[1]
        for i in range(len(self.time_blocks)):
            tokens = self.time_blocks[i](tokens.contiguous().view(b * n, t, c)).view(b, n, t, c)
            space = tokens.permute(0, 2, 1, 3).contiguous().view(b * t, n, c)
            points, virtual = space[:, :n_real], space[:, n_real:]
            virtual = self.space_virtual2point_blocks[i](virtual, points)
            virtual = self.space_virtual_blocks[i](virtual)
            points = self.space_point2virtual_blocks[i](points, virtual)
            tokens = torch.cat([points, virtual], dim=1).view(b, t, n, c).permute(0, 2, 1, 3)
        tokens = tokens[:, :n_real] + init
        return self.flow_head(self.output_norm(tokens))
