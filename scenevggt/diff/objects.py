"""Object states, change events and seat answers: what was added, removed or changed, and when."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer


@dataclass
class Change:
    time_ns: int
    object_id: int
    class_name: str
    kind: str  # added | removed | state | class | moved | confidence
    detail: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def _as_of(timeline: list[tuple[int, list]], times: list[int]) -> dict[int, list]:
    """The latest list at or before each time (empty before the first): block boundaries may differ."""
    timeline = sorted(timeline, key=lambda item: item[0])
    out, k, current = {}, 0, []
    for t in times:
        while k < len(timeline) and timeline[k][0] <= t:
            current = timeline[k][1]
            k += 1
        out[t] = current
    return out


def _first_appearances(per_time: list[tuple[int, list[tuple[tuple, Change]]]]) -> list[Change]:
    """Report a difference when it starts, not again for every later block it persists in."""
    out, active = [], set()
    for _, items in per_time:
        keys = set()
        for key, change in items:
            keys.add(key)
            if key not in active:
                out.append(change)
        active = keys
    return out


def _presence_changes(t: int, in_a: dict, in_b: dict, class_of: Callable,
                      status_of: Callable) -> list[tuple[tuple, Change]]:
    """Ids only in B ('added'), then ids only in A ('removed'), each with its class and state / status."""
    items = [((key, "added"), Change(t, key, class_of(in_b[key]), "added", status_of(in_b[key])))
             for key in sorted(in_b.keys() - in_a.keys())]
    items += [((key, "removed"), Change(t, key, class_of(in_a[key]), "removed", status_of(in_a[key])))
              for key in sorted(in_a.keys() - in_b.keys())]
    return items


def compare_object_states(a: list[tuple[int, list[ObjectState]]], b: list[tuple[int, list[ObjectState]]],
                          pos_tol_m: float, confidence_tol: float) -> list[Change]:
    """At every block time of either run, each run's latest object list (as of that time) is compared:
    objects only in B are 'added', only in A 'removed'; shared ids may differ in state, class, position
    (> pos_tol_m) or confidence (> confidence_tol). A difference is listed once, when it starts."""
    times = sorted({t for t, _ in a} | {t for t, _ in b})
    as_a, as_b = _as_of(a, times), _as_of(b, times)
    per_time = []
    for t in times:
        objs_a = {o.object_id: o for o in as_a[t]}
        objs_b = {o.object_id: o for o in as_b[t]}
        items = _presence_changes(t, objs_a, objs_b, lambda o: o.class_name, lambda o: o.state)
        for oid in sorted(objs_a.keys() & objs_b.keys()):
            oa, ob = objs_a[oid], objs_b[oid]
            if oa.state != ob.state:
                detail = f"{oa.state} -> {ob.state}"
                items.append(((oid, "state", detail), Change(t, oid, oa.class_name, "state", detail)))
            if oa.class_name != ob.class_name:
                detail = f"{oa.class_name} -> {ob.class_name}"
                items.append(((oid, "class", detail), Change(t, oid, oa.class_name, "class", detail)))
            moved = float(np.linalg.norm(np.subtract(oa.position, ob.position)))
            if moved > pos_tol_m:
                items.append(((oid, "moved"), Change(t, oid, oa.class_name, "moved", f"{moved:.6f} m")))
            if abs(oa.confidence - ob.confidence) > confidence_tol:
                items.append(((oid, "confidence"), Change(t, oid, oa.class_name, "confidence",
                                                          f"{oa.confidence:.6f} -> {ob.confidence:.6f}")))
        per_time.append((t, items))
    return _first_appearances(per_time)


def compare_events(a: list[ChangeEvent], b: list[ChangeEvent], time_tol_ns: int = 0) -> list[Change]:
    """Events matched one-to-one by (object, class, kind) with |dt| <= time_tol_ns, earliest first;
    the unmatched ones are 'added' (B only) or 'removed' (A only)."""
    pending_b: dict[tuple, list[int]] = {}
    for e in sorted(b, key=lambda e: e.timestamp_ns):
        pending_b.setdefault((e.object_id, e.class_name, e.kind), []).append(int(e.timestamp_ns))
    out = []
    for e in sorted(a, key=lambda e: (e.timestamp_ns, e.object_id, e.kind)):
        key = (e.object_id, e.class_name, e.kind)
        candidates = pending_b.get(key, [])
        match = next((i for i, t in enumerate(candidates) if abs(t - int(e.timestamp_ns)) <= time_tol_ns), None)
        if match is None:
            out.append(Change(int(e.timestamp_ns), e.object_id, e.class_name, "removed", e.kind))
        else:
            candidates.pop(match)
    for (oid, cls, kind), times in pending_b.items():
        out += [Change(t, oid, cls, "added", kind) for t in times]
    return sorted(out, key=lambda c: (c.time_ns, c.object_id, c.kind, c.detail))


def compare_seats(a: list[tuple[int, list[SeatAnswer]]], b: list[tuple[int, list[SeatAnswer]]]) -> list[Change]:
    """Seat answers as of every block time, like object states; a difference is listed when it starts."""
    times = sorted({t for t, _ in a} | {t for t, _ in b})
    as_a, as_b = _as_of(a, times), _as_of(b, times)
    per_time = []
    for t in times:
        sa = {s.seat_id: s for s in as_a[t]}
        sb = {s.seat_id: s for s in as_b[t]}
        items = _presence_changes(t, sa, sb, lambda s: s.class_name, lambda s: s.status)
        for sid in sorted(sa.keys() & sb.keys()):
            if sa[sid].status != sb[sid].status:
                detail = f"{sa[sid].status} -> {sb[sid].status}"
                items.append(((sid, "state", detail), Change(t, sid, sa[sid].class_name, "state", detail)))
        per_time.append((t, items))
    return _first_appearances(per_time)
