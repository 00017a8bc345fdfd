"""Mutual assignment of a frame's masks to the list's tracklets from tracked-point votes (paper, 3D segmentation).

Conservative on purpose (false negatives over false positives): a mask takes the tracklet with the most
support on it as a candidate; a tracklet then keeps only the one mask, among those that chose it, on which
most of its points fall. Votes between different classes do not count (a bag never becomes a chair), except
between classes of one confusable family (a chair the segmenter calls "couch" in one frame is still it).
"""

from __future__ import annotations

import numpy as np

from scenevggt.memory.class_families import Families, compatible


def count_votes(point_labels: np.ndarray, point_owner: np.ndarray, num_masks: int, num_tracklets: int) -> np.ndarray:
    """votes[m, t] = points of tracklet t that land in mask m (label -1 = background, not counted)."""
    votes = np.zeros((num_masks, num_tracklets), dtype=np.int64)
    hit = point_labels >= 0
    np.add.at(votes, (point_labels[hit], point_owner[hit]), 1)
    return votes


def mutual_assignment(votes: np.ndarray, mask_classes: list[str], tracklet_classes: list[str],
                      min_votes: int = 1, families: Families = ()) -> np.ndarray:
    """For each mask, the index of its tracklet or -1 ("untracked")."""
    votes = np.asarray(votes, dtype=np.int64).copy()
    num_masks, num_tracklets = votes.shape
    result = np.full(num_masks, -1, dtype=np.int64)
    if num_masks == 0 or num_tracklets == 0:
        return result
    same = np.array([[compatible(mc, tc, families) for tc in tracklet_classes] for mc in mask_classes], dtype=bool)
    votes[~same] = 0
    candidate = np.argmax(votes, axis=1)  # ties -> lowest tracklet index
    support = votes[np.arange(num_masks), candidate]
    for t in range(num_tracklets):
        masks = np.flatnonzero((candidate == t) & (support >= max(min_votes, 1)))
        if len(masks):
            best = masks[np.argmax(support[masks])]  # ties -> lowest mask index
            result[best] = t
    return result
