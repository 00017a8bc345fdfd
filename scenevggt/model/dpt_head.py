"""DPT dense head: per-frame depth or point maps (with confidence) from four aggregator layers.

Each read layer's patch tokens are normalised, projected with a 1x1 conv, resized to one of four
scales (x4, x2, x1, x0.5 of the patch grid), fused coarse-to-fine, and upsampled to the image size.
Frames are independent here, so they are processed in chunks to bound memory. With
`feature_only` (the track head's feature extractor) it stops before the output convolutions.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from .activations import activate_dense
from .layers.dpt_fusion import FusionBlock, resize_bilinear


def uv_grid(width: int, height: int, aspect: float, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """[height, width, 2] (x, y) cell centres spanning the image, normalised by its diagonal."""
    diag = (aspect ** 2 + 1.0) ** 0.5
    span_x, span_y = aspect / diag, 1.0 / diag
    xs = torch.linspace(-span_x * (width - 1) / width, span_x * (width - 1) / width, steps=width,
                        dtype=dtype, device=device)
    ys = torch.linspace(-span_y * (height - 1) / height, span_y * (height - 1) / height, steps=height,
                        dtype=dtype, device=device)
    gx, gy = torch.meshgrid(xs, ys, indexing="xy")
    return torch.stack([gx, gy], dim=-1)


def sincos_1d(dim: int, pos: torch.Tensor, omega_0: float = 100.0) -> torch.Tensor:
    """[M] positions -> [M, dim] (sin then cos), computed in float64 and returned as float32."""
    omega = torch.arange(dim // 2, dtype=torch.float64, device=pos.device) / (dim / 2.0)
    omega = 1.0 / omega_0 ** omega
    angle = torch.outer(pos.reshape(-1).to(torch.float64), omega)
    return torch.cat([angle.sin(), angle.cos()], dim=1).float()


def add_uv_embedding(x: torch.Tensor, img_w: int, img_h: int, ratio: float = 0.1) -> torch.Tensor:
    """Adds a sinusoidal embedding of each cell's normalised image position to x [N,C,h,w]."""
    n, c, h, w = x.shape
    grid = uv_grid(w, h, img_w / img_h, x.dtype, x.device).reshape(-1, 2)
    emb = torch.cat([sincos_1d(c // 2, grid[:, 0]), sincos_1d(c // 2, grid[:, 1])], dim=-1).view(h, w, c)
    emb = emb * ratio
    return x + emb.permute(2, 0, 1)[None].expand(n, -1, -1, -1)


class _Scratch(nn.Module):
    """The checkpoint's `scratch` block (its attribute names are the state-dict keys): a 3x3 conv per level
    (`layer1_rn` .. `layer4_rn`, set by name), the fusion blocks and the output convs."""

    refinenet1: FusionBlock
    refinenet2: FusionBlock
    refinenet3: FusionBlock
    refinenet4: FusionBlock
    output_conv1: nn.Conv2d
    output_conv2: nn.Sequential  # only without feature_only


class DPTHead(nn.Module):
    def __init__(self, dim_in: int, patch_size: int = 14, output_dim: int = 4, activation: str = "inv_log",
                 features: int = 256, out_channels: Sequence[int] = (256, 512, 1024, 1024),
                 layers: Sequence[int] = (4, 11, 17, 23), pos_embed: bool = True, feature_only: bool = False,
                 down_ratio: int = 1) -> None:
        super().__init__()
        self.patch_size = patch_size
        self.activation = activation
        self.layers = tuple(layers)
        self.pos_embed = pos_embed
        self.feature_only = feature_only
        self.down_ratio = down_ratio
        oc = list(out_channels)
        self.norm = nn.LayerNorm(dim_in)
        self.projects = nn.ModuleList([nn.Conv2d(dim_in, c, kernel_size=1) for c in oc])
        self.resize_layers = nn.ModuleList([
            nn.ConvTranspose2d(oc[0], oc[0], kernel_size=4, stride=4),
            nn.ConvTranspose2d(oc[1], oc[1], kernel_size=2, stride=2),
            nn.Identity(),
            nn.Conv2d(oc[3], oc[3], kernel_size=3, stride=2, padding=1),
        ])
        self.scratch = _Scratch()
        for i, c in enumerate(oc, start=1):
            setattr(self.scratch, f"layer{i}_rn", nn.Conv2d(c, features, kernel_size=3, padding=1, bias=False))
        self.scratch.refinenet1 = FusionBlock(features)
        self.scratch.refinenet2 = FusionBlock(features)
        self.scratch.refinenet3 = FusionBlock(features)
        self.scratch.refinenet4 = FusionBlock(features, has_skip=False)
        if feature_only:
            self.scratch.output_conv1 = nn.Conv2d(features, features, kernel_size=3, padding=1)
        else:
            self.scratch.output_conv1 = nn.Conv2d(features, features // 2, kernel_size=3, padding=1)
            self.scratch.output_conv2 = nn.Sequential(
                nn.Conv2d(features // 2, 32, kernel_size=3, padding=1),
                nn.ReLU(),
                nn.Conv2d(32, output_dim, kernel_size=1),
            )

    def forward(self, layer_outputs: Sequence[torch.Tensor | None], images_hw: tuple[int, int], patch_start_idx: int,
                frames_chunk_size: int | None = 8) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """layer_outputs: aggregator outputs [B,S,P,2C] (at least this head's layers).

        Returns features [B,S,C,h,w] (feature_only) or (values [B,S,H,W,D], conf [B,S,H,W]).
        """
        tokens = [t for t in (layer_outputs[i] for i in self.layers) if t is not None]
        if len(tokens) != len(self.layers):
            raise ValueError(f"DPT head needs aggregator layers {self.layers}, some were not kept")
        frames = tokens[0].shape[1]
        step = frames if not frames_chunk_size or frames_chunk_size >= frames else frames_chunk_size
        chunks = [[t[:, a:a + step] for t in tokens] for a in range(0, frames, step)]
        if self.feature_only:
            features = [self._features(chunk, images_hw, patch_start_idx) for chunk in chunks]
            return features[0] if len(features) == 1 else torch.cat(features, dim=1)
        parts = [self._dense(chunk, images_hw, patch_start_idx) for chunk in chunks]
        if len(parts) == 1:
            return parts[0]
        return torch.cat([p[0] for p in parts], dim=1), torch.cat([p[1] for p in parts], dim=1)

    def _features(self, tokens: list[torch.Tensor], images_hw: tuple[int, int], patch_start_idx: int) -> torch.Tensor:
        b, s = tokens[0].shape[:2]
        out = self._run(tokens, images_hw, patch_start_idx)
        return out.reshape(b, s, *out.shape[1:])

    def _dense(self, tokens: list[torch.Tensor], images_hw: tuple[int, int],
               patch_start_idx: int) -> tuple[torch.Tensor, torch.Tensor]:
        b, s = tokens[0].shape[:2]
        values, conf = activate_dense(self.scratch.output_conv2(self._run(tokens, images_hw, patch_start_idx)),
                                      self.activation)
        return values.reshape(b, s, *values.shape[1:]), conf.reshape(b, s, *conf.shape[1:])

    def _run(self, tokens: list[torch.Tensor], images_hw: tuple[int, int], patch_start_idx: int) -> torch.Tensor:
        """The fused, upsampled features of B*S frames [B*S,C,h,w], before the output convs."""
        img_h, img_w = images_hw
        b, s = tokens[0].shape[:2]
        gh, gw = img_h // self.patch_size, img_w // self.patch_size
        levels = []
        for k, t in enumerate(tokens):
            x = self.norm(t[:, :, patch_start_idx:].reshape(b * s, gh * gw, t.shape[-1]))
            x = x.permute(0, 2, 1).reshape(b * s, -1, gh, gw)
            x = self.projects[k](x)
            if self.pos_embed:
                x = add_uv_embedding(x, img_w, img_h)
            levels.append(self.resize_layers[k](x))
        out = self._fuse(levels)
        size = (int(gh * self.patch_size / self.down_ratio), int(gw * self.patch_size / self.down_ratio))
        out = resize_bilinear(out, size)
        if self.pos_embed:
            out = add_uv_embedding(out, img_w, img_h)
        return out

    def _fuse(self, levels: list[torch.Tensor]) -> torch.Tensor:
        sc = self.scratch
        l1, l2, l3, l4 = (getattr(sc, f"layer{i}_rn")(x) for i, x in enumerate(levels, start=1))
        out = sc.refinenet4(l4, size=l3.shape[2:])
        out = sc.refinenet3(out, l3, size=l2.shape[2:])
        out = sc.refinenet2(out, l2, size=l1.shape[2:])
        out = sc.refinenet1(out, l1)
        return sc.output_conv1(out)
