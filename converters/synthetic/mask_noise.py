"""`--masks noisy`: turn the exact instance image into what a real instance segmenter (YOLO-seg-like) outputs.

Per object and frame (ids stay the scene's ids: the pipeline treats them as frame-local labels):
- missed detections and flicker: a two-state chain per object (seeded, precomputed for the whole
  recording, so any frame can be regenerated alone): a detected object is missed in the next frame
  with probability MISS_START and a missed one stays missed with MISS_STAY (runs of ~2 frames, about
  7 % of frames missed); masks smaller than SMALL_FRACTION of the image are also missed with
  SMALL_MISS per frame;
- boundaries: the mask is computed at 1/MASK_STRIDE resolution (as YOLO's mask head), upsampled
  bilinearly and cut at a threshold drawn per object and frame from BOUNDARY_THRESHOLD: below 0.5 the
  mask is dilated, above it eroded, by up to ~2 px at 640 px width (in proportion at other sizes);
  dilated pixels take over background and farther objects, never nearer ones;
- class confusion: chair <-> couch and backpack <-> handbag (CONFUSABLE), as a second chain per object
  (enter CONFUSE_START, stay CONFUSE_STAY: runs of ~3 frames, about 7 % of frames);
- false positives: with probability FALSE_POSITIVE_RATE per frame one blob (an ellipse of
  FALSE_POSITIVE_AREA of the image) on the room's structure, of a class from FALSE_POSITIVE_CLASSES,
  with an id from FALSE_POSITIVE_ID up;
- scores: 0.55 + 0.4 * sqrt(min(1, area / 2 % of the image)) + N(0, 0.04), minus 0.2 when the class
  is confused, clipped to [0.3, 0.99]; false positives score 0.3-0.55.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MISS_START = 0.04
MISS_STAY = 0.5
SMALL_FRACTION = 0.0008
SMALL_MISS = 0.3
MASK_STRIDE = 4
BOUNDARY_THRESHOLD = (0.25, 0.75)
CONFUSE_START = 0.025
CONFUSE_STAY = 0.67
CONFUSABLE = {"chair": "couch", "couch": "chair", "backpack": "handbag", "handbag": "backpack"}
FALSE_POSITIVE_RATE = 0.05
FALSE_POSITIVE_AREA = (0.003, 0.012)
FALSE_POSITIVE_CLASSES = ("chair", "backpack", "handbag", "person")
FALSE_POSITIVE_ID = 1000


@dataclass
class Detections:
    """The segmenter's output for one frame: an instance image and a class and score per id in it."""

    instance_ids: np.ndarray  # uint16 HxW, 0 = none
    classes: dict[int, str]
    scores: dict[int, float]


def _chain(rng: np.random.Generator, frames: int, start: float, stay: float) -> np.ndarray:
    draws = rng.random(frames)
    state = np.zeros(frames, dtype=bool)
    on = False
    for i, d in enumerate(draws):
        on = d < (stay if on else start)
        state[i] = on
    return state


class MaskNoise:
    """The noisy segmenter of one recording (seeded; `detect(...)` is a pure function of its frame)."""

    def __init__(self, object_ids: list[int], frames: int, seed: int) -> None:
        self.frames, self.seed = frames, seed
        self.missed = {i: _chain(np.random.default_rng([seed, 31, i]), frames, MISS_START, MISS_STAY)
                       for i in object_ids}
        self.confused = {i: _chain(np.random.default_rng([seed, 32, i]), frames, CONFUSE_START, CONFUSE_STAY)
                         for i in object_ids}

    def detect(self, index: int, exact: np.ndarray, depth: np.ndarray, classes: dict[int, str]) -> Detections:
        """Noisy detections from the exact instance image, its z-depth (for occlusion order) and classes."""
        rng = np.random.default_rng([self.seed, 33, index])
        h, w = exact.shape
        out = np.zeros_like(exact)
        out_classes: dict[int, str] = {}
        scores: dict[int, float] = {}
        counts = np.bincount(exact.ravel(), minlength=1)
        present = [int(i) for i in np.flatnonzero(counts) if i != 0 and int(i) in classes]
        z = np.nan_to_num(depth, nan=np.inf)
        order = sorted(present, key=lambda i: -float(np.median(z[exact == i])))  # far first: near ones win
        rank = np.full(exact.shape, -1, dtype=np.int32)  # depth rank of each pixel's true owner (far = 0)
        for k, obj in enumerate(order):
            rank[exact == obj] = k
        for k, obj in enumerate(order):
            threshold = rng.uniform(*BOUNDARY_THRESHOLD)
            small_miss = rng.random() < SMALL_MISS
            noise = rng.normal(0, 0.04)
            area = int(counts[obj])
            if self.missed.get(obj, np.zeros(self.frames, bool))[index] or \
                    (area < SMALL_FRACTION * h * w and small_miss):
                continue
            mask = self._boundary(exact == obj, threshold)
            mask &= rank <= k  # a dilated mask never covers a nearer object
            if not mask.any():
                continue
            out[mask] = obj
            name = classes[obj]
            confused = name in CONFUSABLE and bool(self.confused.get(obj, np.zeros(self.frames, bool))[index])
            out_classes[obj] = CONFUSABLE[name] if confused else name
            score = 0.55 + 0.4 * np.sqrt(min(1.0, area / (0.02 * h * w))) + noise - (0.2 if confused else 0.0)
            scores[obj] = round(float(np.clip(score, 0.3, 0.99)), 3)
        if rng.random() < FALSE_POSITIVE_RATE:
            self._false_positive(rng, exact, out, out_classes, scores)
        return Detections(out, out_classes, scores)

    @staticmethod
    def _boundary(mask: np.ndarray, threshold: float) -> np.ndarray:
        """The mask as a low-resolution mask head would give it, dilated (threshold < 0.5) or eroded."""
        ys, xs = np.nonzero(mask)
        pad = 3 * MASK_STRIDE
        y0, y1 = max(0, ys.min() - pad), min(mask.shape[0], ys.max() + pad + 1)
        x0, x1 = max(0, xs.min() - pad), min(mask.shape[1], xs.max() + pad + 1)
        roi = mask[y0:y1, x0:x1].astype(np.float32)
        scale = mask.shape[1] / 640 * MASK_STRIDE  # the head's stride in pixels of this image
        size = (max(1, int(round((x1 - x0) / scale))), max(1, int(round((y1 - y0) / scale))))
        low = cv2.GaussianBlur(cv2.resize(roi, size, interpolation=cv2.INTER_AREA), (0, 0), 0.7)
        up = cv2.resize(low, (x1 - x0, y1 - y0), interpolation=cv2.INTER_LINEAR)
        out = np.zeros_like(mask)
        out[y0:y1, x0:x1] = up > threshold
        return out

    @staticmethod
    def _false_positive(rng: np.random.Generator, exact: np.ndarray, out: np.ndarray, classes: dict[int, str],
                        scores: dict[int, float]) -> None:
        h, w = exact.shape
        area = rng.uniform(*FALSE_POSITIVE_AREA) * h * w
        aspect = rng.uniform(0.6, 1.6)
        a, b = np.sqrt(area / np.pi * aspect), np.sqrt(area / np.pi / aspect)
        cx, cy = rng.uniform(a, w - a), rng.uniform(b, h - b)
        name = FALSE_POSITIVE_CLASSES[int(rng.integers(len(FALSE_POSITIVE_CLASSES)))]
        score = round(float(rng.uniform(0.3, 0.55)), 3)
        blob = np.zeros((h, w), dtype=np.uint8)
        cv2.ellipse(blob, (int(round(cx)), int(round(cy))), (max(1, int(round(a))), max(1, int(round(b)))),
                    float(rng.uniform(0, 180)), 0, 360, 1, -1)
        blob = blob.astype(bool) & (exact == 0) & (out == 0)
        if blob.any():
            out[blob] = FALSE_POSITIVE_ID
            classes[FALSE_POSITIVE_ID] = name
            scores[FALSE_POSITIVE_ID] = score
