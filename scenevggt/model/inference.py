"""Running VGGT for inference: no autograd, and the precision each device does best.

CUDA: bf16 autocast where the GPU supports it (compute capability >= 8), fp16 below; the camera,
depth and point heads always compute in fp32 (as upstream). CPU: fp32 unless asked otherwise.
"""

from __future__ import annotations

import contextlib
from typing import Any

import torch

from scenevggt.errors import ModelError

from .vggt import VGGT

_PRECISIONS = {"fp32": torch.float32, "float32": torch.float32, "bf16": torch.bfloat16,
               "bfloat16": torch.bfloat16, "fp16": torch.float16, "float16": torch.float16}


def autocast_dtype(device: torch.device | str, precision: str = "auto") -> torch.dtype:
    """The compute dtype for `device`: 'auto', 'fp32', 'bf16' or 'fp16'."""
    device = torch.device(device)
    if precision == "auto":
        if device.type == "cuda":
            major, _ = torch.cuda.get_device_capability(device)
            return torch.bfloat16 if major >= 8 else torch.float16
        return torch.float32
    if precision not in _PRECISIONS:
        raise ModelError(f"unknown precision {precision!r}; use auto, fp32, bf16 or fp16")
    return _PRECISIONS[precision]


def inference_autocast(device: torch.device | str, precision: str = "auto") -> contextlib.AbstractContextManager[Any]:
    """The autocast context for `precision` on `device` (none for fp32): the one place it is chosen."""
    device = torch.device(device)
    dtype = autocast_dtype(device, precision)
    if dtype == torch.float32:
        return contextlib.nullcontext()
    return torch.autocast(device_type=device.type, dtype=dtype)


def infer(model: VGGT, images: torch.Tensor, query_points: torch.Tensor | None = None, *,
          precision: str = "auto", keep_all_layers: bool | None = None) -> dict:
    """Forward pass under inference_mode and autocast; inputs are moved to the model's device."""
    device = next(model.parameters()).device
    if model.training:
        model.eval()
    with torch.inference_mode(), inference_autocast(device, precision):
        images = images.to(device, torch.float32)
        if query_points is not None:
            query_points = query_points.to(device, torch.float32)
        return model(images, query_points=query_points, keep_all_layers=keep_all_layers)
