"""Object metrics against a scene's ground-truth channels (GT_OBJECTS / GT_EVENTS / GT_SEATS).

Matching rule (documented, deterministic): at every GT object message time, the estimate's latest
object list at or before that time is taken; estimated positions are first moved into the GT world
by the trajectory alignment. Candidate pairs must have the same class and be within `match_radius_m`
(3D distance of the positions); pairs are taken greedily by increasing distance, one-to-one.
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

from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from data_schemas import topics as T
from data_schemas.json_messages import decode_change_events, decode_object_states, decode_seat_answers
from data_schemas.reader import McapFile

from .alignment import Alignment
from .free_seat_rates import FreeSeatRates


@dataclass
class ObjectTimelines:
    objects: list[tuple[int, list]] = field(default_factory=list)
    events: list = field(default_factory=list)
    seats: list[tuple[int, list]] = field(default_factory=list)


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



def read_timelines(path, objects_topic: str, events_topic: str, seats_topic: str) -> ObjectTimelines:
    file = McapFile(path)
    out = ObjectTimelines()
    have = file.topics()
    topics = [t for t in (objects_topic, events_topic, seats_topic) if t in have]
    for msg in file.messages(topics):
        if msg.topic == objects_topic:
            out.objects.append((msg.log_time_ns, decode_object_states(msg.message)))
        elif msg.topic == events_topic:
            out.events.extend(decode_change_events(msg.message))
        else:
            out.seats.append((msg.log_time_ns, decode_seat_answers(msg.message)))
    return out


def has_ground_truth_objects(path) -> bool:
    return T.GT_OBJECTS in McapFile(path).topics()


def _latest(timeline: list[tuple[int, list]], t: int) -> list:
    best = []
    for ts, items in timeline:
        if ts <= t:
            best = items
        else:
            break
    return best


def _greedy_match(gt_items, est_items, est_positions, radius: float) -> list[tuple[int, int]]:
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


def _score_seats(gt: ObjectTimelines, est_seats, alignment: Alignment, radius: float) -> SeatCounts:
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
        pairs = dict(_greedy_match(g_items, e_items, positions, radius))
        for i, g in enumerate(g_items):
            c.answers += 1
            ours = e_items[pairs[i]].status if i in pairs else None
            c.correct += ours == g.status
            if g.status == "free":
                c.free_gt += 1
                c.free_found += ours == "free"
        existing = [s for s in seats_now if s.seat_id not in gone]
        by_est = {j: i for i, j in _greedy_match(existing, e_items, positions, radius)}
        for j, e in enumerate(e_items):
            if e.status == "free":
                c.free_called += 1
                c.free_called_right += j in by_est and existing[by_est[j]].status == "free"
    return c


def evaluate_objects(gt: ObjectTimelines, est: ObjectTimelines, alignment: Alignment | None = None,
                     match_radius_m: float = 0.5, event_window_s: float = 5.0) -> ObjectMetrics:
    alignment = alignment or Alignment.identity()
    est_objects = sorted(est.objects, key=lambda x: x[0])
    est_seats = sorted(est.seats, key=lambda x: x[0])
    gt_ids: set[int] = set()
    est_ids: set[int] = set()
    matched_gt: set[int] = set()
    matched_est: set[int] = set()
    history: dict[int, list[int]] = defaultdict(list)
    votes: dict[int, Counter] = defaultdict(Counter)
    for t, gt_list in sorted(gt.objects, key=lambda x: x[0]):
        g_items = [o for o in gt_list if o.state != "REMOVED"]
        e_items = [o for o in _latest(est_objects, t) if o.state != "REMOVED"]
        gt_ids.update(o.object_id for o in g_items)
        est_ids.update(o.object_id for o in e_items)
        positions = alignment.apply(np.array([o.position for o in e_items]).reshape(-1, 3)) if e_items else []
        for i, j in _greedy_match(g_items, e_items, positions, match_radius_m):
            gid, eid = g_items[i].object_id, e_items[j].object_id
            matched_gt.add(gid)
            matched_est.add(eid)
            history[gid].append(eid)
            votes[eid][gid] += 1
    for _, est_list in est_objects:  # estimated objects seen outside GT times count too
        est_ids.update(o.object_id for o in est_list if o.state != "REMOVED")
    changed = {e.object_id for e in gt.events if e.kind in CHANGE_KINDS}
    switches = sum(sum(1 for a, b in zip(h, h[1:]) if a != b) for gid, h in history.items() if gid not in changed)
    est_to_gt = {eid: c.most_common(1)[0][0] for eid, c in votes.items()}
    detected, gt_changes, false_events = _score_events(gt.events, est.events, est_to_gt, event_window_s)
    seats = _score_seats(gt, est_seats, alignment, match_radius_m)
    return ObjectMetrics(len(gt_ids), len(matched_gt), len(gt_ids - matched_gt), len(est_ids - matched_est),
                         switches, gt_changes, detected, gt_changes - detected, false_events, seats.answers,
                         seats.correct, match_radius_m, event_window_s, seats.free_called,
                         seats.free_called_right, seats.free_gt, seats.free_found)
