"""Output activations of the heads: how raw network outputs become depth, points, confidence and FoV."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def inverse_log(x: torch.Tensor) -> torch.Tensor:
    """sign(x) * (exp|x| - 1): lets a bounded output express points at any distance."""
    return torch.sign(x) * torch.expm1(torch.abs(x))


def activate_pose(enc: torch.Tensor) -> torch.Tensor:
    """Translation and quaternion stay linear; FoV goes through ReLU so it is never negative."""
    return torch.cat([enc[..., :7], F.relu(enc[..., 7:])], dim=-1)


def activate_dense(out: torch.Tensor, activation: str) -> tuple[torch.Tensor, torch.Tensor]:
    """[N,C,H,W] raw -> (values [N,H,W,C-1], confidence 1 + exp(last channel) [N,H,W])."""
    fmap = out.permute(0, 2, 3, 1)
    values, conf = fmap[..., :-1], fmap[..., -1]
    if activation == "exp":
        values = torch.exp(values)
    elif activation == "inv_log":
        values = inverse_log(values)
    else:
        raise ValueError(f"unknown dense activation {activation!r}")
    return values, 1 + conf.exp()
