"""Object metrics against a scene's ground-truth channels (GT_OBJECTS / GT_EVENTS / GT_SEATS).

Matching rule (documented, deterministic): at every GT object message time, the estimate's latest
object list at or before that time is taken; estimated positions are first moved into the GT world
by the trajectory alignment. Candidate pairs must have the same class and be within `match_radius_m`
(3D distance of the positions); pairs are taken greedily by increasing distance, one-to-one.
Only GT objects that are not REMOVED take part, and only estimated objects that are not REMOVED.
- found / missed: GT objects matched at least once / never; hallucinated: estimated objects never
  matched to any GT object.
- ID switches: for each GT object, how often its matched estimated id changes between consecutive
  matches (as in CLEAR-MOT).
- Events: an estimated event detects a GT event of the same kind on the same GT object (estimated id
  mapped to the GT id it was matched to most often) within `event_window_s`; one-to-one, earliest first.
- Seats: at each GT seat message, each GT seat with status free/occupied is matched (class + radius)
  to the estimate's latest seat answers; correct if the status is the same; unmatched counts as wrong.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from data_schemas import topics as T
from data_schemas.json_messages import decode_change_events, decode_object_states, decode_seat_answers
from data_schemas.reader import McapFile

from .alignment import Alignment


@dataclass
class ObjectTimelines:
    objects: list[tuple[int, list]] = field(default_factory=list)
    events: list = field(default_factory=list)
    seats: list[tuple[int, list]] = field(default_factory=list)


@dataclass
class ObjectMetrics:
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
    for d, i, j in sorted(pairs):
        if i not in used_g and j not in used_e:
            used_g.add(i)
            used_e.add(j)
            out.append((i, j))
    return out


def evaluate_objects(gt: ObjectTimelines, est: ObjectTimelines, alignment: Alignment | None = None,
                     match_radius_m: float = 0.5, event_window_s: float = 2.0) -> ObjectMetrics:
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
    switches = sum(sum(1 for a, b in zip(h, h[1:]) if a != b) for h in history.values())
    est_to_gt = {eid: c.most_common(1)[0][0] for eid, c in votes.items()}
    # events
    window = round(event_window_s * 1e9)
    gt_events = sorted(gt.events, key=lambda e: (e.timestamp_ns, e.object_id))
    remaining = sorted(est.events, key=lambda e: (e.timestamp_ns, e.object_id))
    detected = 0
    for ge in gt_events:
        hit = next((k for k, ee in enumerate(remaining) if ee.kind == ge.kind
                    and est_to_gt.get(ee.object_id) == ge.object_id
                    and abs(ee.timestamp_ns - ge.timestamp_ns) <= window), None)
        if hit is not None:
            remaining.pop(hit)
            detected += 1
    # seats
    answers = correct = 0
    for t, gt_list in sorted(gt.seats, key=lambda x: x[0]):
        g_items = [s for s in gt_list if s.status in ("free", "occupied")]
        e_items = _latest(est_seats, t)
        positions = alignment.apply(np.array([s.position for s in e_items]).reshape(-1, 3)) if e_items else []
        pairs = dict(_greedy_match(g_items, e_items, positions, match_radius_m))
        for i, g in enumerate(g_items):
            answers += 1
            if i in pairs and e_items[pairs[i]].status == g.status:
                correct += 1
    return ObjectMetrics(len(gt_ids), len(matched_gt), len(gt_ids - matched_gt), len(est_ids - matched_est),
                         switches, len(gt_events), detected, len(gt_events) - detected, len(remaining), answers,
                         correct, match_radius_m, event_window_s)
