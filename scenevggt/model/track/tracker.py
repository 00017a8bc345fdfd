"""Iterative point tracker (CoTracker / VGGSfM style) over the track head's feature maps.

Queries live in frame 0. Every frame starts at the query position with the query's feature; each
iteration looks up multi-scale correlations around the current positions, feeds them (with the
displacement embedding and the track features) to the update transformer, and applies the
predicted position and feature updates. Frame 0 is reset to the query after every iteration.
"""

from __future__ import annotations

import torch
from torch import nn

from ..layers import Mlp
from .correlation import CorrelationPyramid
from .sampling import flow_embedding, grid_sincos_embedding, sample_points
from .update_former import UpdateFormer


class Tracker(nn.Module):
    def __init__(self, latent_dim: int = 128, hidden_size: int = 384, stride: int = 2, corr_levels: int = 7,
                 corr_radius: int = 4, depth: int = 6, max_scale: float = 518) -> None:
        super().__init__()
        self.latent_dim = latent_dim
        self.stride = stride
        self.corr_levels = corr_levels
        self.corr_radius = corr_radius
        self.max_scale = max_scale
        self.transformer_dim = 3 * latent_dim + 4
        self.corr_mlp = Mlp(corr_levels * (2 * corr_radius + 1) ** 2, hidden_size, latent_dim)
        self.query_ref_token = nn.Parameter(torch.randn(1, 2, self.transformer_dim))
        self.updateformer = UpdateFormer(self.transformer_dim, hidden_size, latent_dim + 2, depth=depth)
        self.fmap_norm = nn.LayerNorm(latent_dim)
        self.ffeat_norm = nn.GroupNorm(1, latent_dim)
        self.ffeat_updater = nn.Sequential(nn.Linear(latent_dim, latent_dim), nn.GELU())
        self.vis_predictor = nn.Sequential(nn.Linear(latent_dim, 1))
        self.conf_predictor = nn.Sequential(nn.Linear(latent_dim, 1))

    def forward(self, query_points: torch.Tensor, fmaps: torch.Tensor,
                iters: int = 4) -> tuple[list[torch.Tensor], torch.Tensor, torch.Tensor]:
        """query_points [B,N,2] (x, y image pixels of frame 0), fmaps [B,S,C,h,w] at 1/stride.

        Returns (per-iteration tracks [B,S,N,2] in image pixels, vis [B,S,N], conf [B,S,N]).
        """
        b, n, _ = query_points.shape
        _, s, c, hh, ww = fmaps.shape
        fmaps = self.fmap_norm(fmaps.permute(0, 1, 3, 4, 2)).permute(0, 1, 4, 2, 3)
        queries = query_points / float(self.stride)
        coords = queries.clone().reshape(b, 1, n, 2).repeat(1, s, 1, 1)
        anchor = coords[:, 0].clone()
        track_feats = sample_points(fmaps[:, 0], coords[:, 0]).unsqueeze(1).repeat(1, s, 1, 1)  # B,S,N,C
        pyramid = CorrelationPyramid(fmaps, levels=self.corr_levels, radius=self.corr_radius)
        pos_table = grid_sincos_embedding(self.transformer_dim, hh, ww).to(query_points.device)
        ref = torch.cat([self.query_ref_token[:, :1], self.query_ref_token[:, 1:2].expand(-1, s - 1, -1)], dim=1)

        history = []
        for _ in range(iters):
            coords = coords.detach()
            corr = pyramid.sample(track_feats, coords)
            corr = self.corr_mlp(corr.permute(0, 2, 1, 3).reshape(b * n, s, corr.shape[-1]))
            flows = (coords - coords[:, :1]).permute(0, 2, 1, 3).reshape(b * n, s, 2)
            flow_emb = flow_embedding(flows, self.latent_dim // 2)
            flow_emb = torch.cat([flow_emb, flows / self.max_scale, flows / self.max_scale], dim=-1)
            feats = track_feats.permute(0, 2, 1, 3).reshape(b * n, s, self.latent_dim)
            x = torch.cat([flow_emb, corr, feats], dim=2)
            pos = sample_points(pos_table.expand(b, -1, -1, -1), coords[:, 0]).reshape(b * n, 1, -1)
            x = x + pos
            x = x + ref.to(x.device).to(x.dtype)
            delta = self.updateformer(x.reshape(b, n, s, -1)).reshape(b * n, s, -1)
            feats = feats.reshape(b * n * s, self.latent_dim)
            feats = self.ffeat_updater(self.ffeat_norm(delta[:, :, 2:].reshape(b * n * s, self.latent_dim))) + feats
            track_feats = feats.reshape(b, n, s, self.latent_dim).permute(0, 2, 1, 3)
            coords = coords + delta[:, :, :2].reshape(b, n, s, 2).permute(0, 2, 1, 3)
            coords[:, 0] = anchor
            history.append(coords * self.stride)

        flat = track_feats.reshape(b * s * n, self.latent_dim)
        vis = torch.sigmoid(self.vis_predictor(flat).reshape(b, s, n))
        conf = torch.sigmoid(self.conf_predictor(flat).reshape(b, s, n))
        return history, vis, conf
