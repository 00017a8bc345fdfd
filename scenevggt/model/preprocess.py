"""Image preprocessing for VGGT with the reference's exact semantics, on in-memory uint8 RGB arrays.

The reference loads files with PIL and resizes with PIL's BICUBIC filter; `pil_bicubic_resize`
reproduces that filter bit for bit in numpy (separable, antialiased when shrinking, 8-bit fixed
point with an 8-bit intermediate after the horizontal pass), so no image library is needed.

Modes (target width 518, sides multiples of 14):
- crop: width 518, height round(h*518/w/14)*14, then a centred crop to 518 if taller;
- pad:  long side 518, short side rounded to a multiple of 14, centred on a white 518x518 canvas.
Mixed sizes are padded (white, centred) to the largest. `PreprocessInfo` records every step so
outputs can be mapped back to the recorded image (`to_recorded` / `to_model`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from scenevggt.errors import ModelError

TARGET_SIZE = 518
_PRECISION_BITS = 32 - 8 - 2


@dataclass(frozen=True)
class PreprocessInfo:
    """How one recorded image became one model input.

    Model pixel (x, y) shows resized-image pixel (x - pad_left, y - pad_top + crop_top); the resized
    image is the recorded one scaled by (resized_w / recorded_w, resized_h / recorded_h).
    Pixel centres are at integer coordinates (OpenCV convention) in every image.
    """

    recorded_hw: tuple[int, int]
    resized_hw: tuple[int, int]
    crop_top: int
    pad_top: int
    pad_left: int
    model_hw: tuple[int, int]

    @property
    def scale_xy(self) -> tuple[float, float]:
        """Recorded pixels per resized pixel, along x and y."""
        return self.recorded_hw[1] / self.resized_hw[1], self.recorded_hw[0] / self.resized_hw[0]

    def to_recorded(self, xy: np.ndarray) -> np.ndarray:
        """Model-input pixel coordinates (..., 2) -> recorded-image pixel coordinates."""
        xy = np.asarray(xy, dtype=np.float64)
        sx, sy = self.scale_xy
        x = (xy[..., 0] - self.pad_left + 0.5) * sx - 0.5
        y = (xy[..., 1] - self.pad_top + self.crop_top + 0.5) * sy - 0.5
        return np.stack([x, y], axis=-1)

    def to_model(self, xy: np.ndarray) -> np.ndarray:
        """Recorded-image pixel coordinates (..., 2) -> model-input pixel coordinates."""
        xy = np.asarray(xy, dtype=np.float64)
        sx, sy = self.scale_xy
        x = (xy[..., 0] + 0.5) / sx - 0.5 + self.pad_left
        y = (xy[..., 1] + 0.5) / sy - 0.5 + self.pad_top - self.crop_top
        return np.stack([x, y], axis=-1)


def _bicubic(x: np.ndarray) -> np.ndarray:
    a = -0.5
    x = np.abs(x)
    return np.where(x < 1.0, ((a + 2.0) * x - (a + 3.0)) * x * x + 1,
                    np.where(x < 2.0, (((x - 5) * x + 8) * x - 4) * a, 0.0))


def _coefficients(in_size: int, out_size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per output pixel: first source index, number of taps, fixed-point weights [out, ksize]."""
    scale = in_size / out_size
    filter_scale = max(scale, 1.0)
    support = 2.0 * filter_scale
    ksize = int(np.ceil(support)) * 2 + 1
    centre = (np.arange(out_size) + 0.5) * scale
    xmin = np.maximum((centre - support + 0.5).astype(np.int64), 0)  # C cast truncates toward zero
    xmax = np.minimum((centre + support + 0.5).astype(np.int64), in_size) - xmin
    taps = np.arange(ksize)
    w = _bicubic((taps[None, :] + xmin[:, None] - centre[:, None] + 0.5) / filter_scale)
    w = np.where(taps[None, :] < xmax[:, None], w, 0.0)
    total = w.sum(axis=1, keepdims=True)
    w = np.where(total != 0.0, w / np.where(total == 0.0, 1.0, total), w)
    fixed = np.where(w < 0, np.trunc(-0.5 + w * (1 << _PRECISION_BITS)), np.trunc(0.5 + w * (1 << _PRECISION_BITS)))
    return xmin, xmax, fixed.astype(np.int64)


def _resample_axis(img: np.ndarray, out_size: int, axis: int) -> np.ndarray:
    """One separable pass along `axis` of a uint8 array, rounding and clipping to uint8 like PIL."""
    in_size = img.shape[axis]
    xmin, _, kk = _coefficients(in_size, out_size)
    ksize = kk.shape[1]
    src = np.moveaxis(img, axis, 0).astype(np.int64)
    idx = np.clip(xmin[:, None] + np.arange(ksize)[None, :], 0, in_size - 1)  # zero weight where clipped
    acc = np.full((out_size,) + src.shape[1:], 1 << (_PRECISION_BITS - 1), dtype=np.int64)
    for k in range(ksize):
        weight = kk[:, k].reshape((out_size,) + (1,) * (src.ndim - 1))
        acc += src[idx[:, k]] * weight
    out = np.clip(acc >> _PRECISION_BITS, 0, 255).astype(np.uint8)
    return np.moveaxis(out, 0, axis)


def pil_bicubic_resize(img: np.ndarray, width: int, height: int) -> np.ndarray:
    """uint8 [H,W,C] -> uint8 [height,width,C], identical to PIL's Image.resize(..., BICUBIC)."""
    out = img
    if width != img.shape[1]:
        out = _resample_axis(out, width, axis=1)
    if height != img.shape[0]:
        out = _resample_axis(out, height, axis=0)
    return out if out is not img else img.copy()


def target_size(height: int, width: int, mode: str = "crop") -> tuple[int, int]:
    """Resized (height, width) before cropping or padding."""
    if mode == "pad" and height > width:
        return TARGET_SIZE, round(width * (TARGET_SIZE / height) / 14) * 14
    return round(height * (TARGET_SIZE / width) / 14) * 14, TARGET_SIZE


def _as_rgb(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ModelError(f"expected a uint8 RGB image HxWx3, got {img.dtype} {img.shape}")
    if img.shape[2] == 4:  # composite onto white, as the reference does for RGBA files
        rgb = img[..., :3].astype(np.float64)
        alpha = img[..., 3:4].astype(np.float64) / 255.0
        img = np.clip(np.round(rgb * alpha + 255.0 * (1 - alpha)), 0, 255).astype(np.uint8)
    return img


def preprocess_images(images: Sequence[np.ndarray], mode: str = "crop") -> tuple[torch.Tensor, list[PreprocessInfo]]:
    """uint8 RGB HxWx3 arrays -> (float32 [N,3,H,W] in [0,1], one PreprocessInfo per image)."""
    if len(images) == 0:
        raise ModelError("at least one image is required")
    if mode not in ("crop", "pad"):
        raise ModelError(f"mode must be 'crop' or 'pad', got {mode!r}")
    tensors, infos = [], []
    for raw in images:
        img = _as_rgb(raw)
        h, w = img.shape[:2]
        new_h, new_w = target_size(h, w, mode)
        arr = pil_bicubic_resize(img, new_w, new_h)
        t = torch.from_numpy(np.ascontiguousarray(arr)).permute(2, 0, 1).float().div(255)
        crop_top = pad_top = pad_left = 0
        if mode == "crop" and new_h > TARGET_SIZE:
            crop_top = (new_h - TARGET_SIZE) // 2
            t = t[:, crop_top:crop_top + TARGET_SIZE, :]
        if mode == "pad":
            pad_top, pad_left = (TARGET_SIZE - t.shape[1]) // 2, (TARGET_SIZE - t.shape[2]) // 2
            t = _pad_white(t, TARGET_SIZE, TARGET_SIZE)
        tensors.append(t)
        infos.append(PreprocessInfo((h, w), (new_h, new_w), crop_top, pad_top, pad_left,
                                    (int(t.shape[1]), int(t.shape[2]))))
    max_h = max(t.shape[1] for t in tensors)
    max_w = max(t.shape[2] for t in tensors)
    if any(t.shape[1:] != (max_h, max_w) for t in tensors):
        for i, t in enumerate(tensors):
            extra_top, extra_left = (max_h - t.shape[1]) // 2, (max_w - t.shape[2]) // 2
            tensors[i] = _pad_white(t, max_h, max_w)
            inf = infos[i]
            infos[i] = PreprocessInfo(inf.recorded_hw, inf.resized_hw, inf.crop_top, inf.pad_top + extra_top,
                                      inf.pad_left + extra_left, (max_h, max_w))
    return torch.stack(tensors), infos


def _pad_white(t: torch.Tensor, height: int, width: int) -> torch.Tensor:
    dh, dw = height - t.shape[1], width - t.shape[2]
    if dh <= 0 and dw <= 0:
        return t
    top, left = dh // 2, dw // 2
    return torch.nn.functional.pad(t, (left, dw - left, top, dh - top), mode="constant", value=1.0)
