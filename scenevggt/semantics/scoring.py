"""Scoring the semantic outputs against a recording's ground truth (instance images, objects, seats).

Used by the end-to-end tests and `benchmarks/semantics_synthetic.py`. Output ids and GT ids are linked
through the pixels: in each frame an output id is the GT object that holds most of its pixels (at least
`min_share` of them). That link, not positions, decides ID switches and which output object "is" a seat.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from data_schemas.records import ObjectState, SeatAnswer


@dataclass
class IdLinks:
    """Per frame {output id: GT id}, and over the whole run the output ids each GT object received."""

    per_frame: list[dict[int, int]] = field(default_factory=list)
    outputs_of: dict[int, set[int]] = field(default_factory=lambda: defaultdict(set))
    gts_of: dict[int, set[int]] = field(default_factory=lambda: defaultdict(set))

    def add_frame(self, out_ids: np.ndarray | None, gt_ids: np.ndarray, min_pixels: int = 20,
                  min_share: float = 0.5) -> dict[int, int]:
        links: dict[int, int] = {}
        if out_ids is not None:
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
                    self.outputs_of[int(g)].add(int(oid))
                    self.gts_of[int(oid)].add(int(g))
        self.per_frame.append(links)
        return links

    def id_switches(self, gt_ids: list[int]) -> dict[int, set[int]]:
        """GT objects (of those given) that were seen under more than one output id."""
        return {g: set(self.outputs_of[g]) for g in gt_ids if len(self.outputs_of.get(g, ())) > 1}

    def merges(self) -> dict[int, set[int]]:
        """Output ids that covered more than one GT object."""
        return {o: set(g) for o, g in self.gts_of.items() if len(g) > 1}

    def output_for(self, gt_id: int, frames: range | None = None) -> set[int]:
        idx = range(len(self.per_frame)) if frames is None else frames
        return {o for i in idx for o, g in self.per_frame[i].items() if g == gt_id}


def seat_block_agrees(ours: list[SeatAnswer], gt: list[SeatAnswer], visible_gt_chairs: set[int],
                      link: dict[int, int]) -> bool:
    """True when every GT chair in view has an answer of ours (linked by id) with the same status."""
    by_gt: dict[int, SeatAnswer] = {}
    for s in ours:
        g = link.get(s.seat_id)
        if g is not None:
            by_gt.setdefault(g, s)
    gt_status = {s.seat_id: s.status for s in gt}
    for chair in visible_gt_chairs:
        mine = by_gt.get(chair)
        if mine is None or mine.status != gt_status.get(chair):
            return False
    return True


def state_of(objects: list[ObjectState], object_id: int) -> str | None:
    for o in objects:
        if o.object_id == object_id:
            return o.state
    return None
