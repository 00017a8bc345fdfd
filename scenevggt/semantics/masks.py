"""2D instance masks as the segmenters return them, and the small image operations on them."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class InstanceMask:
    """One detected instance in one frame: a boolean mask at the colour image's resolution."""

    mask: np.ndarray  # bool HxW
    class_name: str
    score: float = 1.0

    @property
    def area(self) -> int:
        return int(self.mask.sum())


def erode_masks(masks: list[InstanceMask], iterations: int, min_pixels: int) -> list[InstanceMask]:
    """Slight erosion so that mask bleed onto the background does not become 3D points (paper, 3D segmentation)."""
    out = []
    kernel = np.ones((3, 3), np.uint8)
    for m in masks:
        mask = m.mask
        if iterations > 0:
            mask = cv2.erode(mask.astype(np.uint8), kernel, iterations=iterations).astype(bool)
        if int(mask.sum()) >= max(1, min_pixels):
            out.append(InstanceMask(mask, m.class_name, m.score))
    return out


def label_image(masks: list[InstanceMask], shape: tuple[int, int]) -> np.ndarray:
    """int32 HxW: index+1 of the mask covering each pixel, 0 = background.

    Overlapping masks (a bag on a chair) are painted largest first, so the smaller, usually nearer one wins.
    """
    labels = np.zeros(shape, dtype=np.int32)
    order = sorted(range(len(masks)), key=lambda i: (-masks[i].area, i))
    for i in order:
        labels[masks[i].mask] = i + 1
    return labels
