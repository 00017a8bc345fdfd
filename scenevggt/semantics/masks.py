"""2D instance masks as the segmenters return them, and the small image operations on them."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass
class InstanceMask:
    """One detected instance in one frame: a boolean mask at the colour image's resolution."""

    mask: np.ndarray  # bool HxW
    class_name: str
    score: float = 1.0
    _area: int | None = field(default=None, repr=False, compare=False)
    _bbox: tuple[int, int, int, int] | None = field(default=None, repr=False, compare=False)

    @property
    def area(self) -> int:
        if self._area is None:
            self._area = int(np.count_nonzero(self.mask))
        return self._area

    @property
    def bbox(self) -> tuple[int, int, int, int]:
        """(y0, y1, x0, x1), end-exclusive; (0, 0, 0, 0) for an empty mask. Work on this crop, not the image."""
        if self._bbox is None:
            self._bbox = _bbox_of(self.mask)
        return self._bbox


def _bbox_of(mask: np.ndarray) -> tuple[int, int, int, int]:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return (0, 0, 0, 0) if len(rows) == 0 else (int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)


def erode_masks(masks: list[InstanceMask], iterations: int, min_pixels: int) -> list[InstanceMask]:
    """Slight erosion so that mask bleed onto the background does not become 3D points (paper, 3D segmentation).

    A small or thin mask that erosion would shrink below `min_pixels` is kept as it was (a partly hidden
    bag is a few dozen pixels; losing it costs more than its border pixels do); masks smaller than
    `min_pixels` to begin with are dropped as noise."""
    out = []
    kernel = np.ones((3, 3), np.uint8)
    floor = max(1, min_pixels)
    for m in masks:
        if m.area < floor:
            continue
        eroded = InstanceMask(m.mask, m.class_name, m.score, _area=m.area, _bbox=m.bbox)
        if iterations > 0:
            h, w = m.mask.shape
            y0, y1, x0, x1 = m.bbox
            y0, y1, x0, x1 = max(0, y0 - 1), min(h, y1 + 1), max(0, x0 - 1), min(w, x1 + 1)
            crop = cv2.erode(m.mask[y0:y1, x0:x1].astype(np.uint8), kernel, iterations=iterations).astype(bool)
            area = int(np.count_nonzero(crop))
            if area >= floor:
                mask = np.zeros_like(m.mask)
                mask[y0:y1, x0:x1] = crop
                cy0, cy1, cx0, cx1 = _bbox_of(crop)  # the crop's own box, so the image is not scanned again
                eroded = InstanceMask(mask, m.class_name, m.score, _area=area,
                                      _bbox=(y0 + cy0, y0 + cy1, x0 + cx0, x0 + cx1))
        out.append(eroded)
    return out


def label_image(masks: list[InstanceMask], shape: tuple[int, int]) -> np.ndarray:
    """int32 HxW: index+1 of the mask covering each pixel, 0 = background.

    Overlapping masks (a bag on a chair) are painted largest first, so the smaller, usually nearer one wins.
    """
    labels = np.zeros(shape, dtype=np.int32)
    order = sorted(range(len(masks)), key=lambda i: (-masks[i].area, i))
    for i in order:
        y0, y1, x0, x1 = masks[i].bbox
        crop = labels[y0:y1, x0:x1]
        crop[masks[i].mask[y0:y1, x0:x1]] = i + 1
    return labels


def cut_by_border(mask: np.ndarray, border_px: int) -> bool:
    """The mask reaches within `border_px` of the image edge, so the object may continue outside the view.

    A mask spanning more than half the image in either direction counts as whole: such an object may never
    fit the view, and waiting for it would leave it without an id forever."""
    h, w = mask.shape
    b = max(1, border_px)
    touches = mask[:b].any() or mask[-b:].any() or mask[:, :b].any() or mask[:, -b:].any()
    if not touches:
        return False
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return not (rows[-1] - rows[0] + 1 > h / 2 or cols[-1] - cols[0] + 1 > w / 2)
