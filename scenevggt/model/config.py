"""Configuration of the VGGT model.

The defaults describe the published VGGT-1B; smaller values build cheap models for tests that keep
the same parameter naming scheme, so a checkpoint of any size loads with a strict state dict.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from scenevggt.errors import ModelError

# DINOv2 backbones usable as patch embedding: name -> (width, depth, heads). Their width is fixed,
# so embed_dim must equal it.
DINO_VARIANTS: dict[str, tuple[int, int, int]] = {
    "dinov2_vits14_reg": (384, 12, 6),
    "dinov2_vitb14_reg": (768, 12, 12),
    "dinov2_vitl14_reg": (1024, 24, 16),
    "dinov2_vitg2_reg": (1536, 40, 24),
}
PATCH_EMBED_CHOICES = tuple(DINO_VARIANTS) + ("conv",)


@dataclass
class VGGTConfig:
    """Every size knob of VGGT; the defaults are VGGT-1B."""

    img_size: int = 518
    patch_size: int = 14
    embed_dim: int = 1024
    depth: int = 24
    num_heads: int = 16
    patch_embed: str = "dinov2_vitl14_reg"
    camera_trunk_depth: int = 4
    camera_num_heads: int = 16
    dpt_features: int = 256
    dpt_out_channels: tuple[int, ...] = (256, 512, 1024, 1024)
    head_layers: tuple[int, ...] = (4, 11, 17, 23)
    track_features: int = 128
    track_hidden_size: int = 384
    track_dpt_out_channels: tuple[int, ...] = (256, 512, 1024, 1024)
    # Fixed in VGGT-1B; exposed for completeness.
    mlp_ratio: float = 4.0
    num_register_tokens: int = 4
    rope_freq: float = 100.0
    camera_iters: int = 4
    track_iters: int = 4
    dpt_chunk_size: int = 8
    enable_camera: bool = True
    enable_depth: bool = True
    enable_point: bool = True
    enable_track: bool = True

    def __post_init__(self) -> None:
        self.dpt_out_channels = tuple(int(c) for c in self.dpt_out_channels)
        self.head_layers = tuple(int(i) for i in self.head_layers)
        self.track_dpt_out_channels = tuple(int(c) for c in self.track_dpt_out_channels)
        self.validate()

    def validate(self) -> None:
        """Reject sizes the architecture cannot express, with the reason."""
        problems = []
        if self.patch_embed not in PATCH_EMBED_CHOICES:
            problems.append(f"patch_embed {self.patch_embed!r} is not one of {PATCH_EMBED_CHOICES}")
        elif self.patch_embed != "conv" and DINO_VARIANTS[self.patch_embed][0] != self.embed_dim:
            width = DINO_VARIANTS[self.patch_embed][0]
            problems.append(f"patch_embed {self.patch_embed} has width {width}, but embed_dim is {self.embed_dim}")
        if self.embed_dim % self.num_heads:
            problems.append(f"embed_dim {self.embed_dim} is not divisible by num_heads {self.num_heads}")
        elif (self.embed_dim // self.num_heads) % 4:
            problems.append("the attention head dim must be divisible by 4 for 2D RoPE")
        if (2 * self.embed_dim) % self.camera_num_heads:
            problems.append(f"2*embed_dim is not divisible by camera_num_heads {self.camera_num_heads}")
        for name in ("dpt_out_channels", "head_layers", "track_dpt_out_channels"):
            if len(getattr(self, name)) != 4:
                problems.append(f"{name} must have 4 entries, got {getattr(self, name)}")
        if any(not 0 <= i < self.depth for i in self.head_layers):
            problems.append(f"head_layers {self.head_layers} must lie in [0, depth={self.depth})")
        if self.track_hidden_size % 8:
            problems.append(f"track_hidden_size {self.track_hidden_size} must be divisible by 8 (attention heads)")
        if self.dpt_features % 2:
            problems.append("dpt_features must be even")
        if self.img_size % self.patch_size:
            problems.append(f"img_size {self.img_size} is not a multiple of patch_size {self.patch_size}")
        if problems:
            raise ModelError("invalid VGGTConfig: " + "; ".join(problems))

    @property
    def last_layer(self) -> int:
        return self.depth - 1

    def needed_layers(self) -> tuple[int, ...]:
        """Aggregator layers some enabled head reads; the rest need not be kept."""
        needed: set[int] = set()
        if self.enable_camera:
            needed.add(self.last_layer)
        if self.enable_depth or self.enable_point or self.enable_track:
            needed.update(self.head_layers)
        return tuple(sorted(needed))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d
