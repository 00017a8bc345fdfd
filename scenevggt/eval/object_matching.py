"""Which estimated object is which ground-truth object: the one matcher of both object scorers.

Two link rules, each giving one frame's links {estimated id: GT id}:
- `link_by_pixels` (semantic_scoring, on recordings with GT instance images): an estimated id is the GT
  object that holds most of its pixels, at least `min_pixels` of them and at least `min_share` of its area.
  Several estimated ids may link to one GT object (that is an ID switch, or a split).
- `link_by_radius` (`scenevggt eval`, positions only): same class and within `radius` (3-D distance of
  the positions), pairs taken greedily by increasing distance, one-to-one.
`IdLinks` keeps the links frame by frame and answers what both scorers ask of them.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np


class Placed(Protocol):
    class_name: str
    position: Sequence[float]


def link_by_pixels(out_ids: np.ndarray | None, gt_ids: np.ndarray, min_pixels: int = 20,
                   min_share: float = 0.5) -> dict[int, int]:
    """{estimated id: GT id} of one frame's two instance images (0 = no object in either)."""
    links: dict[int, int] = {}
    if out_ids is None:
        return links
    for oid in np.unique(out_ids):
        if oid == 0:
            continue
        gt = gt_ids[out_ids == oid]
        counts = Counter(gt[gt > 0].tolist())
        if not counts:
            continue
        g, n = counts.most_common(1)[0]
        if n >= min_pixels and n >= min_share * len(gt):
            links[int(oid)] = int(g)
    return links


def link_by_radius(gt_items: Sequence[Placed], est_items: Sequence[Placed], est_positions, radius: float,
                   ) -> list[tuple[int, int]]:
    """One-to-one (GT index, estimated index) pairs; `est_positions` are the estimates' positions in the GT
    world (already aligned)."""
    pairs = []
    for i, g in enumerate(gt_items):
        for j, e in enumerate(est_items):
            if g.class_name != e.class_name:
                continue
            d = float(np.linalg.norm(np.subtract(g.position, est_positions[j])))
            if d <= radius:
                pairs.append((d, i, j))
    used_g, used_e, out = set(), set(), []
    for _d, i, j in sorted(pairs):
        if i not in used_g and j not in used_e:
            used_g.add(i)
            used_e.add(j)
            out.append((i, j))
    return out


@dataclass
class IdLinks:
    """Per frame {estimated id: GT id}, and over the whole run the estimated ids each GT object received."""

    per_frame: list[dict[int, int]] = field(default_factory=list)
    outputs_of: dict[int, set[int]] = field(default_factory=lambda: defaultdict(set))
    gts_of: dict[int, set[int]] = field(default_factory=lambda: defaultdict(set))

    def add(self, links: dict[int, int]) -> dict[int, int]:
        """One frame's links, from either rule."""
        for oid, g in links.items():
            self.outputs_of[g].add(oid)
            self.gts_of[oid].add(g)
        self.per_frame.append(links)
        return links

    def add_frame(self, out_ids: np.ndarray | None, gt_ids: np.ndarray, min_pixels: int = 20,
                  min_share: float = 0.5) -> dict[int, int]:
        """One frame linked by the pixel rule."""
        return self.add(link_by_pixels(out_ids, gt_ids, min_pixels, min_share))

    def id_switches(self, gt_ids: list[int]) -> dict[int, set[int]]:
        """GT objects (of those given) that were seen under more than one output id."""
        return {g: set(self.outputs_of[g]) for g in gt_ids if len(self.outputs_of.get(g, ())) > 1}

    def merges(self) -> dict[int, set[int]]:
        """Output ids that covered more than one GT object."""
        return {o: set(g) for o, g in self.gts_of.items() if len(g) > 1}

    def output_for(self, gt_id: int, frames: range | None = None) -> set[int]:
        idx = range(len(self.per_frame)) if frames is None else frames
        return {o for i in idx for o, g in self.per_frame[i].items() if g == gt_id}

    def id_changes(self, gt_id: int) -> int:
        """How often the estimated id linked to `gt_id` changes between consecutive links (as CLEAR-MOT counts)."""
        seq = [o for links in self.per_frame for o, g in links.items() if g == gt_id]
        return sum(1 for a, b in zip(seq, seq[1:]) if a != b)

    def majority(self) -> dict[int, int]:
        """Each estimated id -> the GT id it was linked to in most frames (a tie: the one linked first)."""
        votes: dict[int, Counter] = defaultdict(Counter)
        for links in self.per_frame:
            for oid, g in links.items():
                votes[oid][g] += 1
        return {oid: c.most_common(1)[0][0] for oid, c in votes.items()}
