"""Object metrics against a scene's ground-truth channels (GT_OBJECTS / GT_EVENTS / GT_SEATS).

Matching rule (documented, deterministic): at every GT object message time, the estimate's latest
object list at or before that time is taken; estimated positions are first moved into the GT world
by the trajectory alignment. Candidate pairs must have the same class and be within `match_radius_m`
(3D distance of the positions); pairs are taken greedily by increasing distance, one-to-one
(`object_matching.link_by_radius`).
Only GT objects that are not REMOVED take part, and only estimated objects that are not REMOVED.
- found / missed: GT objects matched at least once / never; hallucinated: estimated objects never
  matched to any GT object.
- ID switches: for each STATIC GT object (one no GT event concerns), how often its matched estimated id
  changes between consecutive matches (as in CLEAR-MOT). A moved or removed object legitimately gets a
  new id or none, so it is not counted.
- Events: only scene changes are scored (kinds in CHANGE_KINDS); "appeared" / "left_view" / "reappeared"
  are observations of the camera, not changes of the scene. A change can only be noticed once its place
  is back in view, so an estimated event detects a GT change when it concerns the same GT object
  (estimated id mapped to the GT id it was matched to most often), comes at most 1 s before and
  `event_window_s` after it, and has a fitting kind: `removed` for a GT removal; `moved` or `removed`
  for a GT move (the old instance is removed and the object re-identified or founded anew at its new
  place). Further estimated change events on a GT object with a GT change in the window explain the same
  change and are not false; every other estimated change event is false.
- Seats: at each estimated seat answer (a block's end), each GT seat with status free/occupied whose chair
  is in view (its GT object RECENT at that time) is matched (class + radius) to the estimate's latest seat answers; correct
  if the status is the same; unmatched counts as wrong. A seat out of view cannot be judged by looking.
  Agreement alone mixes two errors a user must tell apart, so two more rates are given:
  - free-seat precision (safety): of the seats the estimate calls free at an answer, in view or remembered,
    the share matched (class + radius, one-to-one, against every GT seat whose chair still exists) to a
    GT seat that is free. A seat called free with no GT chair within the radius is a phantom free seat
    and counts as wrong: it sends a person to sit where there is no chair.
  - free-seat recall (usefulness): of the GT-free seats in view at an answer, the share the estimate
    matches and calls free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_schemas.timeline import ObjectTimeline

from .alignment import Alignment
from .free_seat_rates import FreeSeatRates
from .object_matching import IdLinks, link_by_radius


@dataclass
class ObjectMetrics(FreeSeatRates):
    gt_objects: int
    found: int
    missed: int
    hallucinated: int
    id_switches: int
    gt_events: int
    events_detected: int
    events_missed: int
    events_false: int
    seat_answers: int
    seat_correct: int
    match_radius_m: float
    event_window_s: float
    seat_free_called: int = 0  # estimated "free" answers (precision's denominator)
    seat_free_called_right: int = 0  # ... matched to a GT-free seat (phantoms and occupied ones are not)
    seat_free_gt: int = 0  # GT-free seats in view (recall's denominator)
    seat_free_found: int = 0  # ... the estimate matched and called free

    @property
    def seat_accuracy(self) -> float | None:
        return self.seat_correct / self.seat_answers if self.seat_answers else None



def _latest(timeline: list[tuple[int, list]], t: int) -> list:
    best = []
    for ts, items in timeline:
        if ts <= t:
            best = items
        else:
            break
    return best


CHANGE_KINDS = ("removed", "moved")
_DETECTS = {"removed": ("removed",), "moved": ("moved", "removed")}
_EARLY_SLACK_NS = 1_000_000_000


def _score_events(gt_events, est_events, est_to_gt: dict[int, int], window_s: float) -> tuple[int, int, int]:
    """(detected, GT changes, false estimated changes) by the rule in the module docstring."""
    window = round(window_s * 1e9)
    changes = sorted((e for e in gt_events if e.kind in CHANGE_KINDS), key=lambda e: (e.timestamp_ns, e.object_id))
    estimated = sorted((e for e in est_events if e.kind in CHANGE_KINDS), key=lambda e: (e.timestamp_ns, e.object_id))

    def concerns(ee, ge) -> bool:
        return (est_to_gt.get(ee.object_id) == ge.object_id
                and ge.timestamp_ns - _EARLY_SLACK_NS <= ee.timestamp_ns <= ge.timestamp_ns + window)

    used: set[int] = set()
    detected = 0
    for ge in changes:
        hit = next((k for k, ee in enumerate(estimated) if k not in used and ee.kind in _DETECTS[ge.kind]
                    and concerns(ee, ge)), None)
        if hit is not None:
            used.add(hit)
            detected += 1
    false_events = sum(1 for k, ee in enumerate(estimated)
                       if k not in used and not any(concerns(ee, ge) for ge in changes))
    return detected, len(changes), false_events


@dataclass
class SeatCounts:
    answers: int = 0
    correct: int = 0
    free_called: int = 0
    free_called_right: int = 0
    free_gt: int = 0
    free_found: int = 0


def _score_seats(gt: ObjectTimeline, est_seats, alignment: Alignment, radius: float) -> SeatCounts:
    c = SeatCounts()
    gt_objects = sorted(gt.objects, key=lambda x: x[0])
    gt_seats = sorted(gt.seats, key=lambda x: x[0])
    for t, e_items in est_seats:  # judged when the answer is given: at each block's end
        latest_objects = _latest(gt_objects, t)
        in_view = {o.object_id for o in latest_objects if o.state == "RECENT"}
        gone = {o.object_id for o in latest_objects if o.state == "REMOVED"}
        seats_now = _latest(gt_seats, t)
        g_items = [s for s in seats_now
                   if s.status in ("free", "occupied") and (not gt_objects or s.seat_id in in_view)]
        positions = alignment.apply(np.array([s.position for s in e_items]).reshape(-1, 3)) if e_items else []
        pairs = dict(link_by_radius(g_items, e_items, positions, radius))
        for i, g in enumerate(g_items):
            c.answers += 1
            ours = e_items[pairs[i]].status if i in pairs else None
            c.correct += ours == g.status
            if g.status == "free":
                c.free_gt += 1
                c.free_found += ours == "free"
        existing = [s for s in seats_now if s.seat_id not in gone]
        by_est = {j: i for i, j in link_by_radius(existing, e_items, positions, radius)}
        for j, e in enumerate(e_items):
            if e.status == "free":
                c.free_called += 1
                c.free_called_right += j in by_est and existing[by_est[j]].status == "free"
    return c


def evaluate_objects(gt: ObjectTimeline, est: ObjectTimeline, alignment: Alignment | None = None,
                     match_radius_m: float = 0.5, event_window_s: float = 5.0) -> ObjectMetrics:
    alignment = alignment or Alignment.identity()
    est_objects = sorted(est.objects, key=lambda x: x[0])
    est_seats = sorted(est.seats, key=lambda x: x[0])
    gt_ids: set[int] = set()
    est_ids: set[int] = set()
    links = IdLinks()
    for t, gt_list in sorted(gt.objects, key=lambda x: x[0]):
        g_items = [o for o in gt_list if o.state != "REMOVED"]
        e_items = [o for o in _latest(est_objects, t) if o.state != "REMOVED"]
        gt_ids.update(o.object_id for o in g_items)
        est_ids.update(o.object_id for o in e_items)
        positions = alignment.apply(np.array([o.position for o in e_items]).reshape(-1, 3)) if e_items else []
        links.add({e_items[j].object_id: g_items[i].object_id
                   for i, j in link_by_radius(g_items, e_items, positions, match_radius_m)})
    matched_gt, matched_est = set(links.outputs_of), set(links.gts_of)
    for _, est_list in est_objects:  # estimated objects seen outside GT times count too
        est_ids.update(o.object_id for o in est_list if o.state != "REMOVED")
    changed = {e.object_id for e in gt.events if e.kind in CHANGE_KINDS}
    switches = sum(links.id_changes(gid) for gid in links.outputs_of if gid not in changed)
    est_to_gt = links.majority()
    detected, gt_changes, false_events = _score_events(gt.events, est.events, est_to_gt, event_window_s)
    seats = _score_seats(gt, est_seats, alignment, match_radius_m)
    return ObjectMetrics(len(gt_ids), len(matched_gt), len(gt_ids - matched_gt), len(est_ids - matched_est),
                         switches, gt_changes, detected, gt_changes - detected, false_events, seats.answers,
                         seats.correct, match_radius_m, event_window_s, seats.free_called,
                         seats.free_called_right, seats.free_gt, seats.free_found)
