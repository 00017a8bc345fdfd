"""Timestamp association, as TUM's associate.py: all pairs within a tolerance, greedily by |dt|, one-to-one."""

from __future__ import annotations

import numpy as np


def associate(first: np.ndarray, second: np.ndarray, max_difference: float, offset: float = 0.0) -> list[tuple[int, int]]:
    """Index pairs (i, j) with |first[i] - (second[j] + offset)| < max_difference, each index used once.

    Works for seconds (float) or nanoseconds (int). Result sorted by i. Ties in |dt| are broken by the
    order (i, j), so the answer is deterministic.
    """
    a = np.asarray(first)
    b = np.asarray(second)
    if len(a) == 0 or len(b) == 0:
        return []
    order_b = np.argsort(b, kind="stable")
    bs = b[order_b] + offset
    lo = np.searchsorted(bs, a - max_difference, side="left")
    hi = np.searchsorted(bs, a + max_difference, side="right")
    cand_i, cand_j, cand_d = [], [], []
    for i in range(len(a)):
        for k in range(lo[i], hi[i]):
            d = abs(a[i] - bs[k])
            if d < max_difference:
                cand_i.append(i)
                cand_j.append(int(order_b[k]))
                cand_d.append(d)
    if not cand_i:
        return []
    ci, cj, cd = np.array(cand_i), np.array(cand_j), np.array(cand_d)
    order = np.lexsort((cj, ci, cd))
    used_a, used_b, pairs = set(), set(), []
    for idx in order:
        i, j = int(ci[idx]), int(cj[idx])
        if i in used_a or j in used_b:
            continue
        used_a.add(i)
        used_b.add(j)
        pairs.append((i, j))
    pairs.sort()
    return pairs


def nearest_within(first: np.ndarray, second: np.ndarray, max_difference: float) -> np.ndarray:
    """For each element of `first`, the index of the nearest element of sorted `second`, or -1."""
    a = np.asarray(first)
    b = np.asarray(second)
    out = np.full(len(a), -1, dtype=np.int64)
    if len(b) == 0:
        return out
    pos = np.searchsorted(b, a)
    for i, p in enumerate(pos):
        best, best_d = -1, None
        for k in (p - 1, p):
            if 0 <= k < len(b):
                d = abs(a[i] - b[k])
                if d <= max_difference and (best_d is None or d < best_d):
                    best, best_d = k, d
        out[i] = best
    return out
