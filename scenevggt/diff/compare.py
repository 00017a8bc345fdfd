"""`diff A B`: every deterministic channel compared, each against its tolerance.

A channel passes when its differences are within tolerance; the whole diff passes when every channel
does. Diagnostics (and any channel marked deterministic=false) are ignored; metadata differences
(config, code version, input digest) are reported but never fail the diff on their own.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from data_schemas import topics as T

from .clouds import compare_clouds
from .metadata import compare_metadata
from .objects import compare_events, compare_object_states, compare_seats
from .poses import compare_poses
from .run_data import POSE_TOPICS, RunData, instance_image_at, load_run

MAX_LISTED = 20  # per section in the readable report; the JSON holds everything
MAX_PIXEL_FRAMES = 100  # instance frames whose pixels are re-read to measure a difference


@dataclass
class Tolerances:
    trans_m: float = 1e-6  # pose translation, max over frames
    rot_deg: float = 1e-4  # pose rotation, max over frames
    points: float = 0.0  # relative difference of the total map point count
    chamfer_m: float = 1e-6  # only with --chamfer
    object_pos_m: float = 1e-6
    object_confidence: float = 1e-6
    object_changes: int = 0  # object-state + event + seat differences allowed
    event_time_s: float = 0.0  # an event may move this much in time and still match
    instance_pixels: float = 0.0  # fraction of differing instance-id pixels (worst frame)

    @staticmethod
    def from_dict(values: dict[str, Any]) -> "Tolerances":
        tol = Tolerances()
        for key, value in values.items():
            if not hasattr(tol, key):
                raise KeyError(key)
            setattr(tol, key, type(getattr(tol, key))(value))
        return tol


@dataclass
class Section:
    name: str
    ok: bool
    summary: str
    details: dict[str, Any] = field(default_factory=dict)
    lines: list[str] = field(default_factory=list)  # readable items (already capped)


@dataclass
class DiffReport:
    a: str
    b: str
    ok: bool
    sections: list[Section]
    metadata_differences: list[tuple[str, Any, Any]]
    ignored_channels: list[str]
    tolerances: Tolerances
    alignment: str

    def to_dict(self) -> dict[str, Any]:
        return {"a": self.a, "b": self.b, "ok": self.ok, "alignment": self.alignment,
                "tolerances": asdict(self.tolerances), "ignored_channels": self.ignored_channels,
                "metadata_differences": [{"key": k, "a": va, "b": vb} for k, va, vb in self.metadata_differences],
                "sections": [{"name": s.name, "ok": s.ok, "summary": s.summary, **s.details} for s in self.sections]}


def _fmt_time(t_ns: int, origin: int) -> str:
    return f"t={(t_ns - origin) / 1e9:.3f}s"


def _channels_section(a: RunData, b: RunData) -> Section:
    only_a = sorted(set(a.schemas) - set(b.schemas))
    only_b = sorted(set(b.schemas) - set(a.schemas))
    schema = sorted(t for t in set(a.schemas) & set(b.schemas) if a.schemas[t] != b.schemas[t])
    ok = not (only_a or only_b or schema)
    lines = [f"only in A: {t}" for t in only_a] + [f"only in B: {t}" for t in only_b] + \
            [f"schema differs on {t}: {a.schemas[t]} vs {b.schemas[t]}" for t in schema]
    summary = "same channels and schemas" if ok else f"{len(only_a)} only in A, {len(only_b)} only in B, " \
                                                     f"{len(schema)} schema changes"
    return Section("channels", ok, summary, {"only_a": only_a, "only_b": only_b, "schema_changed": schema}, lines)


def _pose_sections(a: RunData, b: RunData, tol: Tolerances, align: str, origin: int) -> list[Section]:
    out = []
    for topic in POSE_TOPICS:
        if topic not in a.poses or topic not in b.poses:
            continue
        d = compare_poses(a.poses[topic], b.poses[topic], align)
        ok = (d.matched > 0 and not d.only_a and not d.only_b and d.max_trans_m <= tol.trans_m
              and d.max_rot_deg <= tol.rot_deg)
        summary = (f"{d.matched} frames: translation max {d.max_trans_m:.3g} m rms {d.rms_trans_m:.3g} m, "
                   f"rotation max {d.max_rot_deg:.3g} deg rms {d.rms_rot_deg:.3g} deg")
        if d.only_a or d.only_b:
            summary += f"; {len(d.only_a)} frames only in A, {len(d.only_b)} only in B"
        if align != "none":
            summary += f" (after {align} alignment, scale {d.alignment.scale:.6f})"
        lines = []
        if d.worst_time_ns is not None and d.max_trans_m > tol.trans_m:
            lines.append(f"worst translation at {_fmt_time(d.worst_time_ns, origin)}")
        lines += [f"frame only in A at {_fmt_time(t, origin)}" for t in d.only_a[:MAX_LISTED]]
        lines += [f"frame only in B at {_fmt_time(t, origin)}" for t in d.only_b[:MAX_LISTED]]
        details = {"topic": topic, "matched": d.matched, "only_a": d.only_a, "only_b": d.only_b,
                   "max_trans_m": d.max_trans_m, "rms_trans_m": d.rms_trans_m, "max_rot_deg": d.max_rot_deg,
                   "rms_rot_deg": d.rms_rot_deg, "worst_time_ns": d.worst_time_ns, "scale": d.alignment.scale}
        out.append(Section(f"poses {topic}", ok, summary, details, lines))
    return out


def _changes_section(name: str, changes, allowed: int, origin: int, present: bool) -> Section | None:
    if not present:
        return None
    ok = len(changes) <= allowed
    lines = [f"{_fmt_time(c.time_ns, origin)} #{c.object_id} {c.class_name}: {c.kind} {c.detail}".rstrip()
             for c in changes[:MAX_LISTED]]
    if len(changes) > MAX_LISTED:
        lines.append(f"... {len(changes) - MAX_LISTED} more")
    kinds: dict[str, int] = {}
    for c in changes:
        kinds[c.kind] = kinds.get(c.kind, 0) + 1
    summary = "identical" if not changes else f"{len(changes)} differences (" + \
        ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())) + ")"
    return Section(name, ok, summary, {"differences": [c.to_dict() for c in changes]}, lines)


def _instances_section(a: RunData, b: RunData, tol: Tolerances, origin: int) -> Section | None:
    if T.OUT_INSTANCE_IMAGE not in a.schemas or T.OUT_INSTANCE_IMAGE not in b.schemas:
        return None
    times = sorted(set(a.instance_digests) | set(b.instance_digests))
    differing = [t for t in times if a.instance_digests.get(t) != b.instance_digests.get(t)]
    worst, worst_t, measured = 0.0, None, 0
    for t in differing[:MAX_PIXEL_FRAMES]:
        ia, ib = instance_image_at(a.path, t), instance_image_at(b.path, t)
        measured += 1
        if ia is None or ib is None or ia.shape != ib.shape:
            frac = 1.0
        else:
            frac = float(np.mean(ia != ib))
        if frac > worst:
            worst, worst_t = frac, t
    ok = (not differing) or worst <= tol.instance_pixels
    summary = "identical" if not differing else (f"{len(differing)} of {len(times)} frames differ, worst "
                                                  f"{worst:.2%} of pixels")
    lines = [f"worst frame at {_fmt_time(worst_t, origin)}"] if worst_t is not None else []
    return Section("instance images", ok, summary, {"frames": len(times), "differing_frames": len(differing),
                                                     "measured_frames": measured, "worst_pixel_fraction": worst},
                   lines)


def _raw_sections(a: RunData, b: RunData) -> list[Section]:
    out = []
    for topic in sorted(set(a.raw_digests) | set(b.raw_digests)):
        if topic not in a.schemas or topic not in b.schemas:
            continue  # reported by the channels section
        ma, mb = a.raw_digests.get(topic, []), b.raw_digests.get(topic, [])
        differing = sum(1 for x, y in zip(ma, mb) if x != y) + abs(len(ma) - len(mb))
        ok = differing == 0
        summary = f"{len(ma)} messages identical" if ok else f"{differing} of {max(len(ma), len(mb))} messages differ"
        out.append(Section(f"channel {topic}", ok, summary, {"messages_a": len(ma), "messages_b": len(mb),
                                                               "differing": differing}))
    return out


def diff_runs(a: RunData, b: RunData, tol: Tolerances | None = None, align: str = "none",
              chamfer: bool = False) -> DiffReport:
    tol = tol or Tolerances()
    origins = [int(p.times_ns[0]) for p in list(a.poses.values()) + list(b.poses.values()) if len(p.times_ns)]
    origin = min(origins) if origins else 0
    sections = [_channels_section(a, b)]
    sections += _pose_sections(a, b, tol, align, origin)
    for name, topic, changes in (
            ("object states", T.OBJECT_STATES,
             lambda: compare_object_states(a.objects, b.objects, tol.object_pos_m, tol.object_confidence)),
            ("change events", T.CHANGE_EVENTS, lambda: compare_events(a.events, b.events, round(tol.event_time_s * 1e9))),
            ("seats", T.SEATS, lambda: compare_seats(a.seats, b.seats))):
        present = topic in a.schemas and topic in b.schemas
        section = _changes_section(name, changes() if present else [], tol.object_changes, origin, present)
        if section:
            sections.append(section)
    if T.MAP_POINTS in a.schemas and T.MAP_POINTS in b.schemas:
        c = compare_clouds(a.cloud_counts, b.cloud_counts, a.cloud_points if chamfer else None,
                           b.cloud_points if chamfer else None)
        ok = c.relative_count_diff <= tol.points and (c.chamfer_m is None or c.chamfer_m <= tol.chamfer_m)
        summary = f"{c.points_a} vs {c.points_b} points in {c.blocks_a} vs {c.blocks_b} blocks"
        if c.count_mismatch_blocks:
            summary += f"; counts differ in {c.count_mismatch_blocks} blocks"
        if c.chamfer_m is not None:
            summary += f"; Chamfer {c.chamfer_m:.3g} m"
        sections.append(Section("map points", ok, summary, asdict(c)))
    inst = _instances_section(a, b, tol, origin)
    if inst:
        sections.append(inst)
    sections += _raw_sections(a, b)
    return DiffReport(str(a.path), str(b.path), all(s.ok for s in sections), sections,
                      compare_metadata(a.metadata, b.metadata), sorted(set(a.ignored) | set(b.ignored)), tol, align)


def diff_files(path_a: str | os.PathLike, path_b: str | os.PathLike, tol: Tolerances | None = None,
               align: str = "none", chamfer: bool = False) -> DiffReport:
    a = load_run(Path(path_a), with_points=chamfer)
    b = load_run(Path(path_b), with_points=chamfer)
    return diff_runs(a, b, tol, align, chamfer)
