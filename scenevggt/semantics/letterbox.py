"""Undo Ultralytics' letterbox on masks returned at the network-input resolution.

Ultralytics resizes the image by r = min(H_in/H, W_in/W), keeping the aspect ratio, and pads the rest
symmetrically (content rows start at round(pad_h - 0.1), columns at round(pad_w - 0.1)). Resizing the
padded mask straight to the image size, as the authors' code does, shifts and stretches masks on any
input whose aspect ratio differs from the network input's (non-4:3 for a 640x480 input).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class LetterboxWindow:
    """Where the image content lies inside the letterboxed network input."""

    top: int
    left: int
    height: int
    width: int


def content_window(input_hw: tuple[int, int], image_hw: tuple[int, int]) -> LetterboxWindow:
    """The content rectangle of an image of size `image_hw` letterboxed into `input_hw` (both (h, w))."""
    in_h, in_w = input_hw
    h, w = image_hw
    gain = min(in_h / h, in_w / w)
    cw, ch = max(round(w * gain), 1), max(round(h * gain), 1)
    pad_w, pad_h = (in_w - cw) / 2, (in_h - ch) / 2
    top, left = max(round(pad_h - 0.1), 0), max(round(pad_w - 0.1), 0)
    return LetterboxWindow(top, left, min(ch, in_h - top), min(cw, in_w - left))


def unletterbox_masks(masks: np.ndarray, image_hw: tuple[int, int]) -> np.ndarray:
    """masks [N, h_in, w_in] (0/1 or probabilities) -> bool [N, H, W] aligned with the original image."""
    masks = np.asarray(masks)
    h, w = image_hw
    if masks.ndim != 3:
        raise ValueError(f"masks must be [N, H, W], got shape {masks.shape}")
    if masks.shape[0] == 0:
        return np.zeros((0, h, w), dtype=bool)
    win = content_window(masks.shape[1:], image_hw)
    out = np.empty((masks.shape[0], h, w), dtype=bool)
    for i, m in enumerate(masks):
        crop = m[win.top:win.top + win.height, win.left:win.left + win.width].astype(np.float32)
        if crop.shape != (h, w):
            crop = cv2.resize(crop, (w, h), interpolation=cv2.INTER_LINEAR)
        out[i] = crop > 0.5
    return out
