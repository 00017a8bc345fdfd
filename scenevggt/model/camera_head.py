"""Camera head: predicts the 9-number pose encoding per frame by iterative refinement.

It reads the camera token of the last aggregator layer. Each iteration embeds the current estimate
(a learned empty token at first), uses it to modulate the normalised camera tokens (AdaLN: shift,
scale, gate), runs a small transformer across the frames' camera tokens, and adds a predicted delta.
"""

from __future__ import annotations

import torch
from torch import nn

from .activations import activate_pose
from .layers import Block, Mlp

POSE_DIM = 9  # translation (3), quaternion xyzw (4), fov_h, fov_w


class CameraHead(nn.Module):
    def __init__(self, dim_in: int, trunk_depth: int = 4, num_heads: int = 16, mlp_ratio: float = 4.0) -> None:
        super().__init__()
        self.trunk = nn.Sequential(
            *[Block(dim_in, num_heads, mlp_ratio=mlp_ratio, init_values=0.01) for _ in range(trunk_depth)]
        )
        self.token_norm = nn.LayerNorm(dim_in)
        self.trunk_norm = nn.LayerNorm(dim_in)
        self.empty_pose_tokens = nn.Parameter(torch.zeros(1, 1, POSE_DIM))
        self.embed_pose = nn.Linear(POSE_DIM, dim_in)
        self.poseLN_modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim_in, 3 * dim_in))
        self.adaln_norm = nn.LayerNorm(dim_in, elementwise_affine=False, eps=1e-6)
        self.pose_branch = Mlp(dim_in, dim_in // 2, POSE_DIM)

    def forward(self, last_layer: torch.Tensor, iterations: int = 4) -> list[torch.Tensor]:
        """last_layer [B,S,P,2C] -> list of `iterations` activated encodings [B,S,9]."""
        cam = self.token_norm(last_layer[:, :, 0])
        b, s, _ = cam.shape
        estimate = None
        history = []
        for _ in range(iterations):
            if estimate is None:
                cond = self.embed_pose(self.empty_pose_tokens.expand(b, s, -1))
            else:
                cond = self.embed_pose(estimate.detach())
            shift, scale, gate = self.poseLN_modulation(cond).chunk(3, dim=-1)
            x = gate * (self.adaln_norm(cam) * (1 + scale) + shift) + cam
            delta = self.pose_branch(self.trunk_norm(self.trunk(x)))
            estimate = delta if estimate is None else estimate + delta
            history.append(activate_pose(estimate))
        return history
