"""Random weights for tests and benchmarks that exercise every parameter.

Default init leaves LayerNorm at (1, 0), LayerScale near 0 and the FoV output often at ReLU's zero,
so many parameters barely change the outputs; comparing two implementations under it proves
little. `stress_init_` re-draws those so each parameter visibly moves the outputs.
"""

from __future__ import annotations

import torch
from torch import nn

from scenevggt.model.layers import LayerScale


@torch.no_grad()
def stress_init_(model: nn.Module, seed: int = 0) -> nn.Module:
    """Re-draw norms, layer scales, learned tokens and biases in place, deterministically from `seed`."""
    gen = torch.Generator().manual_seed(seed)

    def draw(t: torch.Tensor, std: float, mean: float = 0.0) -> None:
        t.copy_((torch.randn(t.shape, generator=gen) * std + mean).to(t.dtype))

    for module in model.modules():
        if isinstance(module, (nn.LayerNorm, nn.GroupNorm)) and module.weight is not None:
            draw(module.weight, 0.2, 1.0)
            draw(module.bias, 0.1)
        elif isinstance(module, LayerScale):
            draw(module.gamma, 0.1, 0.5)
        elif isinstance(module, (nn.Linear, nn.Conv2d, nn.ConvTranspose2d)):
            if module.bias is not None:
                draw(module.bias, 0.02)
        elif isinstance(module, nn.MultiheadAttention):
            draw(module.in_proj_bias, 0.02)
            draw(module.out_proj.bias, 0.02)
    for name, p in model.named_parameters():
        leaf = name.rsplit(".", 1)[-1]
        if leaf in ("camera_token", "register_token", "register_tokens", "cls_token", "empty_pose_tokens",
                    "query_ref_token", "virual_tracks", "mask_token"):
            draw(p, 1.0)
    camera = getattr(model, "camera_head", None)
    if camera is not None:
        camera.pose_branch.fc2.bias[7:] += 1.0  # keep the FoV away from ReLU's flat zero
    return model
