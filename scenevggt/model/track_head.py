"""Track head: a DPT feature extractor (half resolution, features only) feeding the point tracker."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from .dpt_head import DPTHead
from .track import Tracker


class TrackHead(nn.Module):
    def __init__(self, dim_in: int, patch_size: int = 14, features: int = 128, hidden_size: int = 384,
                 out_channels: Sequence[int] = (256, 512, 1024, 1024), layers: Sequence[int] = (4, 11, 17, 23),
                 iters: int = 4) -> None:
        super().__init__()
        self.iters = iters
        self.feature_extractor = DPTHead(dim_in, patch_size=patch_size, features=features, out_channels=out_channels,
                                         layers=layers, pos_embed=False, feature_only=True, down_ratio=2)
        self.tracker = Tracker(latent_dim=features, hidden_size=hidden_size, stride=2)

    def forward(self, layer_outputs: Sequence[torch.Tensor | None], images_hw: tuple[int, int], patch_start_idx: int,
                query_points: torch.Tensor, iters: int | None = None,
                frames_chunk_size: int | None = 8) -> tuple[list[torch.Tensor], torch.Tensor, torch.Tensor]:
        fmaps = self.feature_extractor(layer_outputs, images_hw, patch_start_idx, frames_chunk_size=frames_chunk_size)
        return self.tracker(query_points, fmaps, iters=self.iters if iters is None else iters)
