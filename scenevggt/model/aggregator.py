"""The VGGT backbone: patch tokens of every frame, refined by alternating frame and global attention.

Each frame gets one camera token and a few register tokens in front of its patch tokens; frame 0
has its own learned pair (it defines the world frame), all other frames share the second pair.
Frame attention mixes tokens within one frame, global attention across all frames of the batch item.
Layer i's output is cat(frame_i, global_i) along channels, [B, S, P, 2C].

Memory: upstream keeps all `depth` layer outputs although the heads read four of them. Here only
the layers in `keep` are materialised; the others are returned as None.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import nn
from torch.utils.checkpoint import checkpoint

from .config import DINO_VARIANTS, VGGTConfig
from .layers import Block, PatchEmbed, RoPE2D, patch_positions
from .layers.dino import DinoViT

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def first_frame_split(token: torch.Tensor, batch: int, frames: int) -> torch.Tensor:
    """(1, 2, X, C) learned tokens -> (B*S, X, C): slot 0 for frame 0, slot 1 for the other frames."""
    first = token[:, :1].expand(batch, 1, *token.shape[2:])
    rest = token[:, 1:].expand(batch, frames - 1, *token.shape[2:])
    return torch.cat([first, rest], dim=1).reshape(batch * frames, *token.shape[2:])


class Aggregator(nn.Module):
    def __init__(self, cfg: VGGTConfig) -> None:
        super().__init__()
        self.patch_size = cfg.patch_size
        self.depth = cfg.depth
        if cfg.patch_embed == "conv":
            self.patch_embed: nn.Module = PatchEmbed(cfg.patch_size, cfg.embed_dim)
        else:
            width, vit_depth, vit_heads = DINO_VARIANTS[cfg.patch_embed]
            self.patch_embed = DinoViT(cfg.img_size, cfg.patch_size, width, vit_depth, vit_heads,
                                       num_register_tokens=cfg.num_register_tokens)
        self.rope = RoPE2D(cfg.rope_freq)
        blocks = lambda: nn.ModuleList(  # noqa: E731
            [Block(cfg.embed_dim, cfg.num_heads, mlp_ratio=cfg.mlp_ratio, init_values=0.01, qk_norm=True,
                   rope=self.rope) for _ in range(cfg.depth)]
        )
        self.frame_blocks = blocks()
        self.global_blocks = blocks()
        self.camera_token = nn.Parameter(torch.randn(1, 2, 1, cfg.embed_dim) * 1e-6)
        self.register_token = nn.Parameter(torch.randn(1, 2, cfg.num_register_tokens, cfg.embed_dim) * 1e-6)
        self.patch_start_idx = 1 + cfg.num_register_tokens

    def forward(self, images: torch.Tensor, keep: Iterable[int] | None = None) -> tuple[list, int]:
        """images [B,S,3,H,W] in [0,1] -> (per-layer outputs [B,S,P,2C] or None, patch_start_idx).

        keep: layer indices to return; None keeps all layers (upstream behaviour).
        """
        b, s, c_in, h, w = images.shape
        if c_in != 3:
            raise ValueError(f"expected 3 image channels, got {c_in}")
        keep_set = set(range(self.depth)) if keep is None else set(keep)
        mean = torch.tensor(IMAGENET_MEAN, device=images.device).view(1, 1, 3, 1, 1)
        std = torch.tensor(IMAGENET_STD, device=images.device).view(1, 1, 3, 1, 1)
        images = ((images - mean) / std).reshape(b * s, 3, h, w).to(self.camera_token.dtype)
        patches = self.patch_embed(images)
        specials = [first_frame_split(self.camera_token, b, s), first_frame_split(self.register_token, b, s)]
        tokens = torch.cat(specials + [patches], dim=1)
        _, p, c = tokens.shape
        pos = patch_positions(b * s, h // self.patch_size, w // self.patch_size, self.patch_start_idx,
                              images.device)
        pos_global = pos.reshape(b, s * p, 2)

        outputs: list[torch.Tensor | None] = []
        for i in range(self.depth):
            tokens = self._run(self.frame_blocks[i], tokens.reshape(b * s, p, c), pos)
            frame_out = tokens.reshape(b, s, p, c) if i in keep_set else None
            tokens = self._run(self.global_blocks[i], tokens.reshape(b, s * p, c), pos_global)
            if frame_out is not None:
                outputs.append(torch.cat([frame_out, tokens.reshape(b, s, p, c)], dim=-1))
            else:
                outputs.append(None)
            del frame_out
        return outputs, self.patch_start_idx

    def _run(self, block: nn.Module, x: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        if self.training and torch.is_grad_enabled():
            return checkpoint(block, x, pos, use_reentrant=False)
        return block(x, pos=pos)
