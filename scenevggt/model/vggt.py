"""VGGT: feed-forward cameras, depth, point maps and tracks for a set of frames.

Output dictionary and shapes are those of the reference implementation (facebookresearch/vggt),
so code and numbers can be compared one to one. Differences are about memory only: the aggregator
keeps just the layers the heads read (unless `keep_all_layers`), and the dense heads run in frame
chunks (as upstream does).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from scenevggt.errors import ModelError

from .aggregator import Aggregator
from .camera_head import CameraHead
from .config import VGGTConfig
from .dpt_head import DPTHead
from .track_head import TrackHead


@dataclass
class EncodedFrames:
    """The aggregator's output for one set of frames: what the camera, dense and track heads all read."""

    layers: list[torch.Tensor | None]  # per aggregator layer, float32 [B,S,P,2C]; None where no head reads it
    patch_start: int  # index of the first patch token (after camera and register tokens)
    image_hw: tuple[int, int]

    @property
    def device(self) -> torch.device:
        return next(t for t in self.layers if t is not None).device


class VGGT(nn.Module):
    def __init__(self, config: VGGTConfig | None = None, keep_all_layers: bool = False) -> None:
        super().__init__()
        cfg = config if config is not None else VGGTConfig()
        self.config = cfg
        self.keep_all_layers = keep_all_layers
        dim = 2 * cfg.embed_dim
        # Registration order matches the checkpoint: aggregator, camera, point, depth, track.
        self.aggregator = Aggregator(cfg)
        self.camera_head = (CameraHead(dim, cfg.camera_trunk_depth, cfg.camera_num_heads, cfg.mlp_ratio)
                            if cfg.enable_camera else None)
        self.point_head = (DPTHead(dim, cfg.patch_size, output_dim=4, activation="inv_log", features=cfg.dpt_features,
                                   out_channels=cfg.dpt_out_channels, layers=cfg.head_layers)
                           if cfg.enable_point else None)
        self.depth_head = (DPTHead(dim, cfg.patch_size, output_dim=2, activation="exp", features=cfg.dpt_features,
                                   out_channels=cfg.dpt_out_channels, layers=cfg.head_layers)
                           if cfg.enable_depth else None)
        self.track_head = (TrackHead(dim, cfg.patch_size, features=cfg.track_features,
                                     hidden_size=cfg.track_hidden_size, out_channels=cfg.track_dpt_out_channels,
                                     layers=cfg.head_layers, iters=cfg.track_iters)
                           if cfg.enable_track else None)

    def encode(self, images: torch.Tensor, keep_all_layers: bool | None = None) -> EncodedFrames:
        """Run the aggregator once: the tokens every head reads (float32), kept as long as the caller keeps them.

        images [S,3,H,W] or [B,S,3,H,W] in [0,1]. Only the layers the heads read are kept unless
        `keep_all_layers` (then every layer, as upstream returns them).
        """
        if images.dim() == 4:
            images = images.unsqueeze(0)
        if images.dim() != 5 or images.shape[2] != 3:
            raise ModelError(f"images must be [S,3,H,W] or [B,S,3,H,W], got {tuple(images.shape)}")
        h, w = images.shape[-2:]
        p = self.config.patch_size
        if h % p or w % p:
            raise ModelError(f"image size {h}x{w} is not a multiple of the patch size {p}")
        keep_all = self.keep_all_layers if keep_all_layers is None else keep_all_layers
        keep = None if keep_all else self.config.needed_layers()
        layers, start = self.aggregator(images, keep=keep)
        # The heads always see float32 tokens (they are float32 already unless the weights are half).
        layers = [t.float() if t is not None else None for t in layers]
        return EncodedFrames(layers=layers, patch_start=start, image_hw=(h, w))

    def predict_heads(self, encoded: EncodedFrames, heads: tuple[str, ...] = ("camera", "depth", "point")) -> dict:
        """Camera / depth / point heads on encoded frames, always in fp32 (as upstream), whatever the autocast."""
        out: dict = {}
        layers, start, hw = encoded.layers, encoded.patch_start, encoded.image_hw
        chunk = self.config.dpt_chunk_size
        with torch.autocast(encoded.device.type, enabled=False):
            if "camera" in heads and self.camera_head is not None:
                poses = self.camera_head(layers[-1], iterations=self.config.camera_iters)
                out["pose_enc"] = poses[-1]
                out["pose_enc_list"] = poses
            if "depth" in heads and self.depth_head is not None:
                out["depth"], out["depth_conf"] = self.depth_head(layers, hw, start, frames_chunk_size=chunk)
            if "point" in heads and self.point_head is not None:
                out["world_points"], out["world_points_conf"] = self.point_head(layers, hw, start,
                                                                                frames_chunk_size=chunk)
        return out

    def track(self, encoded: EncodedFrames, query_points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor,
                                                                                  torch.Tensor]:
        """Tracks of query points [N,2] or [B,N,2] (frame-0 pixels): final positions [B,S,N,2], vis, conf.

        Like upstream, the track head runs under the caller's autocast.
        """
        if self.track_head is None:
            raise ModelError("this model was built without a track head (VGGTConfig.enable_track)")
        if query_points.dim() == 2:
            query_points = query_points.unsqueeze(0)
        tracks, vis, conf = self.track_head(encoded.layers, encoded.image_hw, encoded.patch_start,
                                            query_points.to(encoded.device),
                                            frames_chunk_size=self.config.dpt_chunk_size)
        return tracks[-1], vis, conf

    def forward(self, images: torch.Tensor, query_points: torch.Tensor | None = None,
                keep_all_layers: bool | None = None) -> dict:
        """The reference's output dictionary: encode once, then every head, then tracks when queries are given.

        images [S,3,H,W] or [B,S,3,H,W] in [0,1]; query_points [N,2] or [B,N,2], frame-0 pixels (x, y).
        Returns pose_enc [B,S,9], pose_enc_list, depth [B,S,H,W,1], depth_conf [B,S,H,W],
        world_points [B,S,H,W,3], world_points_conf, and with queries track [B,S,N,2], vis, conf;
        in eval mode also the input images.
        """
        if images.dim() == 4:
            images = images.unsqueeze(0)
        encoded = self.encode(images, keep_all_layers=keep_all_layers)
        out = self.predict_heads(encoded)
        if self.track_head is not None and query_points is not None:
            out["track"], out["vis"], out["conf"] = self.track(encoded, query_points)
        if not self.training:
            out["images"] = images
        return out
