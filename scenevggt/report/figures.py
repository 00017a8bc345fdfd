"""The report's panels as Plotly figures, built from `ReportData` alone (no I/O).

Every figure carries its panel title in its own layout, so the title appears in the page only once
Plotly has drawn the figure: a browser test that finds each title knows the scripts ran.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .data import ReportData
from .subsample import (MAX_BLOCKS, MAX_ERROR_SAMPLES, MAX_MAP_POINTS_3D, MAX_MAP_POINTS_TOP, MAX_POSES, even_indices,
                        kept_note)

STATE_COLOURS = {"RECENT": "#2ca02c", "RETAINED": "#ff7f0e", "REMOVED": "#7f7f7f"}
SEAT_COLOURS = {"free": "#2ca02c", "occupied": "#d62728", "unknown": "#bdbdbd"}
EVENT_SYMBOLS = {"appeared": "circle", "left_view": "triangle-down", "reappeared": "triangle-up",
                 "removed": "x", "moved": "diamond"}
TITLES = {
    "trajectory-top": "Trajectory, top view",
    "trajectory-3d": "Trajectory and map, 3-D",
    "errors": "Translation and rotation error over time",
    "objects": "Object timeline",
    "seats": "Seat answers over time",
    "diagnostics": "Diagnostics per block",
}
STAGE_KEYS = ("geometry.total_s", "map.update_s", "semantics.stage_s")  # the stages of a block, in order


@dataclass
class Panel:
    key: str
    title: str
    figure: Any | None = None  # a plotly Figure (or its dict); None: the panel is left out and `note` says why
    note: str = ""
    html: str = ""  # extra content below the figure (already escaped)
    subsampled: list[str] = field(default_factory=list)


def plotly_go():
    import plotly.graph_objects as go

    return go


def top_view_axes(positions: np.ndarray) -> tuple[int, int]:
    """The two axes with the largest spread of the camera path (camera worlds have y or z up)."""
    spread = np.ptp(positions, axis=0) if len(positions) > 1 else np.ones(3)
    a, b = sorted(np.argsort(spread)[-2:])
    return int(a), int(b)


def with_point_colours(fig, colours: list[str] | None):
    """The figure as a dict, its first trace (the map points) given per-point colours afterwards: Plotly's
    Python validation of 30 000 colour strings takes seconds, and plotly.js checks them anyway."""
    out = fig.to_plotly_json()
    if colours is not None and out["data"] and out["data"][0].get("name", "").endswith("map points"):
        out["data"][0]["marker"]["color"] = colours
    return out


def _apply(matrix: np.ndarray | None, points: np.ndarray) -> np.ndarray:
    if matrix is None or not len(points):
        return np.asarray(points, np.float64)
    return np.asarray(points, np.float64) @ matrix[:3, :3].T + matrix[:3, 3]


def _moves(data: ReportData, matrix: np.ndarray | None) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(old place, new place, label) of each `moved` event, aligned like the trajectory."""
    out = []
    for e in data.events:
        if e.kind != "moved" or e.position is None or e.from_position is None:
            continue
        a, b = _apply(matrix, np.array([list(e.from_position), list(e.position)]))
        out.append((a, b, f"{e.class_name} {e.object_id} moved"))
    return out


def map_sample(data: ReportData, matrix: np.ndarray | None, limit: int,
               where: str) -> tuple[np.ndarray, list[str] | None, str | None]:
    """At most `limit` map points (aligned by `matrix`), their colours, and the page's note when some were left out."""
    idx = even_indices(len(data.map_points), limit)
    pts = _apply(matrix, data.map_points[idx]).astype(np.float32)
    colours = None
    if data.map_colors is not None:
        colours = [f"rgb({r},{g},{b})" for r, g, b in data.map_colors[idx].tolist()]
    return pts, colours, kept_note(f"map points in {where}", len(idx), len(data.map_points))


def _trajectory_lines(data: ReportData) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, list[str]]:
    """(estimate, GT or None, alignment or None, subsample notes): aligned as `eval` aligns when GT is there."""
    notes = []
    if data.gt is not None:
        est, gt, matrix = data.gt.est_positions, data.gt.gt_positions, data.gt.alignment_matrix
    else:
        est, gt, matrix = data.positions, None, None
    idx = even_indices(len(est), MAX_POSES)
    notes.append(kept_note("poses", len(idx), len(est)))
    return est[idx], None if gt is None else gt[idx], matrix, [n for n in notes if n]


def trajectory_panels(data: ReportData) -> list[Panel]:
    go = plotly_go()
    est, gt, matrix, notes = _trajectory_lines(data)
    pts, colours, top_note = map_sample(data, matrix, MAX_MAP_POINTS_TOP, "the top view")
    pts3, colours3, three_note = map_sample(data, matrix, MAX_MAP_POINTS_3D, "the 3-D view")
    kind = data.gt.metrics["alignment"] if data.gt is not None else None
    est_name = f"estimate ({kind}-aligned)" if kind else "estimate"
    i, j = top_view_axes(gt if gt is not None else est)
    names = "xyz"
    top = go.Figure()
    if len(pts):
        top.add_trace(go.Scattergl(x=pts[:, i], y=pts[:, j], mode="markers", name="map points",
                                   marker=dict(size=2, color="#9e9e9e"), hoverinfo="skip"))
    if gt is not None:
        top.add_trace(go.Scatter(x=gt[:, i], y=gt[:, j], mode="lines", name="ground truth",
                                 line=dict(color="#333333", width=2)))
    top.add_trace(go.Scatter(x=est[:, i], y=est[:, j], mode="lines", name=est_name,
                             line=dict(color="#1f77b4", width=2)))
    for a, b, label in _moves(data, matrix):
        top.add_trace(go.Scatter(x=[a[i], b[i]], y=[a[j], b[j]], mode="lines+markers", name=label,
                                 line=dict(color="#9467bd", dash="dot"),
                                 marker=dict(symbol=["circle-open", "diamond"])))
    top.update_layout(title=dict(text=TITLES["trajectory-top"]), xaxis_title=f"{names[i]} [m]",
                      yaxis_title=f"{names[j]} [m]", yaxis=dict(scaleanchor="x", scaleratio=1), height=520)
    three = go.Figure()
    if len(pts3):
        three.add_trace(go.Scatter3d(x=pts3[:, 0], y=pts3[:, 1], z=pts3[:, 2], mode="markers", name="map points",
                                     marker=dict(size=1.5, color="#9e9e9e"), hoverinfo="skip"))
    if gt is not None:
        three.add_trace(go.Scatter3d(x=gt[:, 0], y=gt[:, 1], z=gt[:, 2], mode="lines", name="ground truth",
                                     line=dict(color="#333333", width=4)))
    three.add_trace(go.Scatter3d(x=est[:, 0], y=est[:, 1], z=est[:, 2], mode="lines", name=est_name,
                                 line=dict(color="#1f77b4", width=4)))
    for a, b, label in _moves(data, matrix):
        three.add_trace(go.Scatter3d(x=[a[0], b[0]], y=[a[1], b[1]], z=[a[2], b[2]], mode="lines+markers",
                                     name=label, line=dict(color="#9467bd", width=5), marker=dict(size=3)))
    three.update_layout(title=dict(text=TITLES["trajectory-3d"]), height=620,
                        scene=dict(aspectmode="data", xaxis_title="x [m]", yaxis_title="y [m]", zaxis_title="z [m]"))
    note = data.note_no_gt if data.gt is None else ""
    return [Panel("trajectory-top", TITLES["trajectory-top"], with_point_colours(top, colours),
                  _joined(note, top_note), subsampled=notes + [n for n in [top_note] if n]),
            Panel("trajectory-3d", TITLES["trajectory-3d"], with_point_colours(three, colours3),
                  _joined(note, three_note), subsampled=notes + [n for n in [three_note] if n])]


def _joined(*notes: str | None) -> str:
    """A panel's note: the reasons and subsampling it should state, in one line."""
    return "; ".join(n for n in notes if n)


def _block_spans(data: ReportData) -> list[tuple[float, float, dict]]:
    """(start s, end s, diagnostics) per block; a block starts where the previous one ended."""
    spans, previous = [], 0.0
    for d in sorted(data.diagnostics, key=lambda d: d.get("timestamp_ns", 0)):
        end = (int(d.get("timestamp_ns", data.start_ns)) - data.start_ns) / 1e9
        spans.append((previous, end, d))
        previous = end
    return spans


def failed_tracking_spans(data: ReportData) -> list[tuple[float, float]]:
    """Blocks in which the odometry failure count grew (the counter is cumulative over the run)."""
    out, seen = [], 0.0
    for start, end, d in _block_spans(data):
        failures = float(d.get("geometry.odometry_failures", seen))
        if failures > seen:
            out.append((start, end))
        seen = max(seen, failures)
    return out


def error_panel(data: ReportData) -> Panel:
    if data.gt is None:
        return Panel("errors", TITLES["errors"], None, data.note_no_gt or "no ground truth")
    go = plotly_go()
    from plotly.subplots import make_subplots

    g = data.gt
    idx = even_indices(len(g.times_s), MAX_ERROR_SAMPLES)
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    fig.add_trace(go.Scatter(x=g.times_s[idx], y=g.trans_err_m[idx], mode="lines", name="translation error [m]",
                             line=dict(color="#d62728")), row=1, col=1)
    fig.add_trace(go.Scatter(x=g.times_s[idx], y=g.rot_err_deg[idx], mode="lines", name="rotation error [deg]",
                             line=dict(color="#1f77b4")), row=2, col=1)
    no_depth = np.asarray(data.frames_without_depth_s, np.float64)
    if len(no_depth):
        shown = no_depth[even_indices(len(no_depth), MAX_ERROR_SAMPLES)]
        fig.add_trace(go.Scatter(x=shown, y=np.zeros(len(shown)), mode="markers", name="frame without depth",
                                 marker=dict(symbol="line-ns-open", size=12, color="#8c564b")), row=1, col=1)
    for k, (a, b) in enumerate(failed_tracking_spans(data)[:200]):
        label = {"annotation_text": "tracking failed"} if k == 0 else {}  # once (None would print "new text")
        fig.add_vrect(x0=a, x1=b, fillcolor="#ff9896", opacity=0.35, line_width=0, **label)
    fig.update_yaxes(title_text="translation [m]", row=1, col=1)
    fig.update_yaxes(title_text="rotation [deg]", row=2, col=1)
    fig.update_xaxes(title_text="time [s]", row=2, col=1)
    fig.update_layout(title=dict(text=TITLES["errors"]), height=520)
    notes = [n for n in [kept_note("error samples", len(idx), len(g.times_s))] if n]
    marks = (f"{len(no_depth)} frames without depth marked; {len(failed_tracking_spans(data))} blocks with a "
             f"tracking failure shaded")
    return Panel("errors", TITLES["errors"], fig, html=f"<p class='note'>{marks}</p>", subsampled=notes)


def state_runs(timeline: list[tuple[int, list]], key_of, value_of, start_ns: int, end_s: float):
    """Per key, the runs of equal value over the timeline: {key: [(t0 s, t1 s, value), ...]}."""
    runs: dict = {}
    times = [(t - start_ns) / 1e9 for t, _ in timeline]
    for k, (_t, items) in enumerate(timeline):
        t1 = times[k + 1] if k + 1 < len(times) else max(end_s, times[k])
        for item in items:
            key, value = key_of(item), value_of(item)
            rows = runs.setdefault(key, [])
            if rows and rows[-1][2] == value and abs(rows[-1][1] - times[k]) < 1e-9:
                rows[-1] = (rows[-1][0], t1, value)
            else:
                rows.append((times[k], t1, value))
    return runs


def state_bars(go, runs: dict, label_of, colours: dict):
    """One line trace per value with None gaps: compact however many rows and runs there are."""
    traces = []
    for value, colour in colours.items():
        xs, ys = [], []
        for key, rows in runs.items():
            for t0, t1, v in rows:
                if v == value:
                    xs += [t0, t1, None]
                    ys += [label_of(key), label_of(key), None]
        if xs:
            traces.append(go.Scatter(x=xs, y=ys, mode="lines", name=value, line=dict(color=colour, width=12),
                                     connectgaps=False))
    return traces


def end_time_s(data: ReportData) -> float:
    return float(data.pose_times_s[-1]) if len(data.pose_times_s) else 0.0


def object_panel(data: ReportData) -> Panel:
    if not data.objects:
        return Panel("objects", TITLES["objects"], None, "the output has no object states (no segmenter)")
    go = plotly_go()
    timeline = sorted(data.objects, key=lambda x: x[0])
    classes = {o.object_id: o.class_name for _, objs in timeline for o in objs}
    label = lambda oid: f"{oid} {classes.get(oid, '?')}"  # noqa: E731
    runs = state_runs(timeline, lambda o: o.object_id, lambda o: o.state, data.start_ns, end_time_s(data))
    runs = dict(sorted(runs.items()))
    fig = go.Figure(state_bars(go, runs, label, STATE_COLOURS))
    by_kind: dict[str, list] = {}
    for e in data.events:
        by_kind.setdefault(e.kind, []).append(e)
    for kind, events in sorted(by_kind.items()):
        fig.add_trace(go.Scatter(x=[(e.timestamp_ns - data.start_ns) / 1e9 for e in events],
                                 y=[label(e.object_id) for e in events], mode="markers", name=f"event: {kind}",
                                 text=[e.detail or "" for e in events],
                                 marker=dict(symbol=EVENT_SYMBOLS.get(kind, "star"), size=11, color="#000000",
                                             line=dict(width=1, color="#ffffff"))))
    fig.update_layout(title=dict(text=TITLES["objects"]), xaxis_title="time [s]",
                      yaxis=dict(type="category", categoryorder="array", categoryarray=[label(k) for k in runs]),
                      height=max(320, 110 + 30 * len(runs)))
    return Panel("objects", TITLES["objects"], fig,
                 html="<p class='note'>moved objects: a dotted line from the old place to the new in the top view</p>")


def _spoken(data: ReportData, count: int = 4) -> list[tuple[float, str]]:
    from scenevggt.eval.seat_answers_file import TimedSeatAnswer, format_answer

    timeline = sorted(data.seats, key=lambda x: x[0])
    picks = sorted({int(k) for k in np.round(np.linspace(0, len(timeline) - 1, min(count, len(timeline))))})
    return [((timeline[k][0] - data.start_ns) / 1e9,
             format_answer(TimedSeatAnswer(timeline[k][0], data.start_ns, list(timeline[k][1])))) for k in picks]


def seat_panel(data: ReportData) -> Panel:
    if not data.seats:
        return Panel("seats", TITLES["seats"], None, "the output has no seat answers (no segmenter)")
    go = plotly_go()
    from html import escape

    timeline = sorted(data.seats, key=lambda x: x[0])
    runs = state_runs(timeline, lambda s: s.seat_id, lambda s: s.status, data.start_ns, end_time_s(data))
    runs = dict(sorted(runs.items()))
    label = lambda sid: f"seat {sid}"  # noqa: E731
    fig = go.Figure(state_bars(go, runs, label, SEAT_COLOURS))
    spoken = _spoken(data)
    fig.add_trace(go.Scatter(x=[t for t, _ in spoken], y=[label(next(iter(runs)))] * len(spoken), mode="markers",
                             name="spoken answer (below)", marker=dict(symbol="star", size=12, color="#17becf")))
    fig.update_layout(title=dict(text=TITLES["seats"]), xaxis_title="time [s]",
                      yaxis=dict(type="category", categoryorder="array", categoryarray=[label(k) for k in runs]),
                      height=max(300, 110 + 34 * len(runs)))
    items = "".join(f"<li><pre>{escape(text)}</pre></li>" for _, text in spoken)
    return Panel("seats", TITLES["seats"], fig, html=f"<p>What the user hears:</p><ol class='spoken'>{items}</ol>")


def diagnostics_panel(data: ReportData) -> Panel:
    if not data.diagnostics:
        return Panel("diagnostics", TITLES["diagnostics"], None, "the output has no diagnostics channel")
    go = plotly_go()
    from plotly.subplots import make_subplots

    spans = _block_spans(data)
    idx = even_indices(len(spans), MAX_BLOCKS)
    blocks = [int(spans[k][2].get("block_index", k)) for k in idx]
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.1)
    for key in STAGE_KEYS:
        if any(key in spans[k][2] for k in idx):
            fig.add_trace(go.Bar(x=blocks, y=[float(spans[k][2].get(key, 0.0)) for k in idx], name=key),
                          row=1, col=1)
    if any("block.total_s" in spans[k][2] for k in idx):
        fig.add_trace(go.Scatter(x=blocks, y=[float(spans[k][2].get("block.total_s", np.nan)) for k in idx],
                                 mode="lines", name="block.total_s", line=dict(color="#000000")), row=1, col=1)
    key = "memory.peak_rss_mb"
    if any(key in spans[k][2] for k in idx):
        fig.add_trace(go.Scatter(x=blocks, y=[float(spans[k][2].get(key, np.nan)) for k in idx], mode="lines",
                                 name="peak memory [MB]", line=dict(color="#9467bd")), row=2, col=1)
    fig.update_layout(title=dict(text=TITLES["diagnostics"]), barmode="stack", height=520)
    fig.update_yaxes(title_text="seconds", row=1, col=1)
    fig.update_yaxes(title_text="peak RSS [MB]", row=2, col=1)
    fig.update_xaxes(title_text="block", row=2, col=1)
    notes = [n for n in [kept_note("blocks", len(idx), len(spans))] if n]
    return Panel("diagnostics", TITLES["diagnostics"], fig, subsampled=notes)


def run_panels(data: ReportData) -> list[Panel]:
    return [*trajectory_panels(data), error_panel(data), object_panel(data), seat_panel(data), diagnostics_panel(data)]

