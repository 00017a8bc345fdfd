"""Keyframe choice: the frames with the most ORB features, since blur kills features (paper, Global alignment)."""

from __future__ import annotations

import numpy as np

from data_schemas.records import Frame


def orb_feature_count(rgb: np.ndarray, max_features: int = 5000, width: int = 0) -> int:
    """Number of ORB keypoints OpenCV finds in the image: a cheap sharpness / texture score.

    `width` > 0 counts on the image reduced to that width (area averaging): blur that kills features at
    full size kills them at half size too, and at 640x480 the full-size count is a quarter of the cost
    of a replayed frame's bookkeeping.
    """
    import cv2

    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if 0 < width < grey.shape[1]:
        height = max(1, int(round(grey.shape[0] * width / grey.shape[1])))
        grey = cv2.resize(grey, (width, height), interpolation=cv2.INTER_AREA)
    return len(cv2.ORB.create(nfeatures=max_features).detect(grey, None))


def select_keyframes(counts: list[int] | np.ndarray, k: int, strategy: str = "orb") -> list[int]:
    """Indices (ascending) of the block frames to keep as keyframes.

    "orb": the k highest counts (ties -> earlier frame); "orb_uniform": the best of each of k equal
    segments; "previous_block": every frame (the authors' k = n).
    """
    counts = np.asarray(counts, dtype=np.int64)
    n = len(counts)
    if n == 0:
        return []
    if strategy == "previous_block":
        return list(range(n))
    k = min(k, n)
    if strategy == "orb":
        order = np.lexsort((np.arange(n), -counts))  # by count descending, then index ascending
        return sorted(int(i) for i in order[:k])
    if strategy == "orb_uniform":
        bounds = np.linspace(0, n, k + 1).round().astype(int)
        return [int(lo + np.argmax(counts[lo:hi])) for lo, hi in zip(bounds[:-1], bounds[1:]) if hi > lo]
    raise ValueError(f"unknown keyframe strategy {strategy!r}")


def block_keyframes(frames: list[Frame], k: int, strategy: str, max_features: int = 5000, width: int = 0) -> list[int]:
    """The block's keyframes by ORB count, among the frames with sensor depth when the block has any.

    A keyframe anchors the next list: a colour frame whose depth the sensor dropped gives that list no
    depth to scale on and its instance masks no 3-D points to carry, however sharp it is.
    """
    if strategy == "previous_block":
        return list(range(len(frames)))
    counts = [orb_feature_count(f.rgb, max_features, width) for f in frames]
    if any(f.depth is not None for f in frames):
        counts = [c if f.depth is not None else -1 for c, f in zip(counts, frames)]
    return select_keyframes(counts, k, strategy)
