"""The summary card: what ran (input, settings, weights, code) and the headline metrics with the thresholds
that judge them.

The thresholds are the report's defaults, one place to read and change them:
- ATE RMSE (sim3) <= 0.05 m: a good RGB-D SLAM result on TUM-like rooms (the synthetic scene scores ~2 mm);
- free-seat precision >= 0.99 (safety: a seat we call free must be free and must exist);
- free-seat recall >= 0.8 (usefulness: most free seats in view are found);
- 0 ID switches, 0 missed and 0 false change events; 0 skipped frames; 0 odometry failures.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from html import escape
from typing import Any

from .data import ReportData


@dataclass(frozen=True)
class Threshold:
    label: str
    key: str  # in the metric dict built below
    limit: float
    higher_is_better: bool
    unit: str = ""

    def judge(self, value: float | None) -> str:
        if value is None:
            return "n/a"
        ok = value >= self.limit if self.higher_is_better else value <= self.limit
        return "pass" if ok else "FAIL"

    def text(self) -> str:
        return f"{'>=' if self.higher_is_better else '<='} {self.limit:g}{self.unit}"


THRESHOLDS = (
    Threshold("ATE RMSE", "ate_rmse", 0.05, False, " m"),
    Threshold("free-seat precision (safety)", "seat_free_precision", 0.99, True),
    Threshold("free-seat recall (usefulness)", "seat_free_recall", 0.8, True),
    Threshold("free-seat agreement", "seat_accuracy", 0.9, True),
    Threshold("ID switches", "id_switches", 0, False),
    Threshold("change events missed", "events_missed", 0, False),
    Threshold("false change events", "events_false", 0, False),
    Threshold("skipped frames", "skipped_frames", 0, False),
    Threshold("odometry failures", "odometry_failures", 0, False),
)


def skipped_frames(data: ReportData) -> int | None:
    total, done = data.replay.get("frames_total"), data.replay.get("frames_processed")
    if total is None or done is None:
        return None
    return max(0, int(total) - int(done))


def headline_metrics(data: ReportData) -> dict[str, float | None]:
    out: dict[str, float | None] = {"skipped_frames": skipped_frames(data)}
    failures = [d["geometry.odometry_failures"] for d in data.diagnostics if "geometry.odometry_failures" in d]
    out["odometry_failures"] = max(failures) if failures else None
    if data.gt is not None:
        m = data.gt.metrics
        out["ate_rmse"] = m.get("ate_rmse")
        for key in ("seat_free_precision", "seat_free_recall", "seat_accuracy", "id_switches", "events_missed",
                    "events_false"):
            out[key] = m.get("objects", {}).get(key)
    return out


def _fmt(value: Any) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float) and not value.is_integer():
        return f"{value:.4f}"
    return f"{value:g}" if isinstance(value, (int, float)) else str(value)


def summary_html(data: ReportData, subsampled: list[str]) -> str:
    r, cfg = data.replay, data.config
    first, last = r.get("first_frame_ns"), r.get("last_frame_ns")
    duration = f"{(int(last) - int(first)) / 1e9:.2f} s" if first and last else "n/a"
    rows = [
        ("output", data.path.name),
        ("input", f"{r.get('input_name', 'n/a')} (sha256 {r.get('input_sha256', 'n/a')[:16]})"),
        ("ground truth", data.gt_path.name if data.gt_path else "none"),
        ("duration", duration),
        ("frames", f"{r.get('frames_processed', len(data.pose_times_s))} processed of {r.get('frames_total', 'n/a')}, "
                   f"{r.get('blocks', len(data.diagnostics))} blocks"),
        ("backend", str(cfg.get("geometry", {}).get("backend", "n/a"))),
        ("segmenter", str(cfg.get("semantics", {}).get("segmenter", "n/a"))),
        ("weights digest", r.get("weights_sha256", "n/a")),
        ("code version", f"{r.get('code_version', 'n/a')} (commit {r.get('git_commit', 'n/a')[:12]})"),
        ("map points", f"{len(data.map_points)}"),
    ]
    table = "".join(f"<tr><th>{escape(k)}</th><td>{escape(str(v))}</td></tr>" for k, v in rows)
    metrics = headline_metrics(data)
    judged = "".join(
        f"<tr class='{t.judge(metrics.get(t.key)).lower().replace('/', '')}'><th>{escape(t.label)}</th>"
        f"<td>{escape(_fmt(metrics.get(t.key)))}</td><td>{escape(t.text())}</td>"
        f"<td>{t.judge(metrics.get(t.key))}</td></tr>"
        for t in THRESHOLDS if t.key in metrics)
    notes = [data.note_no_gt] if data.note_no_gt else []
    notes += [f"subsampled for the page: {s}" for s in dict.fromkeys(subsampled)]
    note_html = "".join(f"<p class='note'>{escape(n)}</p>" for n in notes)
    config = escape(json.dumps(cfg, indent=1, sort_keys=True))
    return (f"<table class='facts'>{table}</table>"
            f"<h3>Headline metrics</h3><table class='metrics'><tr><th>metric</th><th>value</th><th>threshold</th>"
            f"<th>verdict</th></tr>{judged}</table>{note_html}"
            f"<details><summary>configuration</summary><pre>{config}</pre></details>")
