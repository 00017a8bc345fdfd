"""`scenevggt diff A B --html`: both runs on the same axes, and the diff's out-of-tolerance items listed."""

from __future__ import annotations

from html import escape

import numpy as np

from .data import ReportData
from .figures import (SEAT_COLOURS, STATE_COLOURS, Panel, end_time_s, map_sample, plotly_go, state_bars, state_runs,
                      top_view_axes, with_point_colours)
from .page import build_page
from .subsample import MAX_ERROR_SAMPLES, MAX_MAP_POINTS_TOP, MAX_POSES, even_indices, kept_note

DIFF_TITLES = {
    "diff-top": "Both runs, top view",
    "diff-distance": "Distance between the runs' camera positions over time",
    "diff-objects": "Object timelines, A and B",
    "diff-seats": "Seat answers, A and B",
    "diff-blocks": "Block time, A and B",
}


def _aligned_b(a: ReportData, b: ReportData, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(common times s, A positions, B positions moved onto A as diff --align does) at the frames both have."""
    from scenevggt.eval.alignment import align_positions

    common, ia, ib = np.intersect1d(np.round(a.pose_times_s * 1e6), np.round(b.pose_times_s * 1e6),
                                    return_indices=True)
    pa, pb = a.positions[ia], b.positions[ib]
    if kind != "none" and len(pa) >= 3:
        al = align_positions(pb, pa, kind)
        pb = al.apply(pb)
    return common / 1e6, pa, pb


def _items_html(report) -> str:
    rows = []
    for s in report.sections:
        items = "".join(f"<li>{escape(str(line))}</li>" for line in s.lines)
        rows.append(f"<tr class='{'pass' if s.ok else 'fail'}'><th>{escape(s.name)}</th><td>{escape(s.summary)}"
                    f"{f'<ul>{items}</ul>' if items and not s.ok else ''}</td><td>{'ok' if s.ok else 'DIFF'}</td></tr>")
    verdict = "within tolerance" if report.ok else "DIFFERENT (outside tolerance)"
    meta = "".join(f"<li>{escape(f'{k}: {va!r} -> {vb!r}')}</li>" for k, va, vb in report.metadata_differences[:30])
    return (f"<p><b>A</b>: {escape(str(report.a))}<br><b>B</b>: {escape(str(report.b))}<br>alignment of B onto A: "
            f"{escape(report.alignment)}</p><h3>Result: {verdict}</h3>"
            f"<table class='metrics'><tr><th>section</th><th>out-of-tolerance items</th><th>verdict</th></tr>"
            f"{''.join(rows)}</table>"
            + (f"<details><summary>metadata differences (informational)</summary><ul>{meta}</ul></details>"
               if meta else ""))


def diff_panels(a: ReportData, b: ReportData, align: str) -> list[Panel]:
    go = plotly_go()
    times, pa, pb = _aligned_b(a, b, align)
    notes = [n for n in [kept_note("poses", min(len(pa), MAX_POSES), len(pa))] if n]
    idx = even_indices(len(pa), MAX_POSES)
    pts, colours, map_note = map_sample(a, None, MAX_MAP_POINTS_TOP, "the top view")
    notes += [map_note] if map_note else []
    i, j = top_view_axes(pa if len(pa) else a.positions)
    top = go.Figure()
    if len(pts):
        top.add_trace(go.Scattergl(x=pts[:, i], y=pts[:, j], mode="markers", name="A's map points",
                                   marker=dict(size=2, color="#9e9e9e"), hoverinfo="skip", opacity=0.5))
    top.add_trace(go.Scatter(x=pa[idx, i], y=pa[idx, j], mode="lines", name="A", line=dict(color="#333333", width=3)))
    top.add_trace(go.Scatter(x=pb[idx, i], y=pb[idx, j], mode="lines", name=f"B ({align}-aligned)" if align != "none"
                             else "B", line=dict(color="#d62728", width=2, dash="dash")))
    top.update_layout(title=dict(text=DIFF_TITLES["diff-top"]), xaxis_title=f"{'xyz'[i]} [m]",
                      yaxis_title=f"{'xyz'[j]} [m]", yaxis=dict(scaleanchor="x", scaleratio=1), height=520)
    k = even_indices(len(times), MAX_ERROR_SAMPLES)
    dist = go.Figure(go.Scatter(x=times[k], y=np.linalg.norm(pa - pb, axis=1)[k], mode="lines", name="|A - B|",
                                line=dict(color="#d62728")))
    dist.update_layout(title=dict(text=DIFF_TITLES["diff-distance"]), xaxis_title="time [s]",
                       yaxis_title="distance [m]", height=360)
    panels = [Panel("diff-top", DIFF_TITLES["diff-top"], with_point_colours(top, colours), subsampled=notes),
              Panel("diff-distance", DIFF_TITLES["diff-distance"], dist)]
    for key, attr, colours, id_of, value_of, label in (
            ("diff-objects", "objects", STATE_COLOURS, lambda o: o.object_id, lambda o: o.state, "object"),
            ("diff-seats", "seats", SEAT_COLOURS, lambda s: s.seat_id, lambda s: s.status, "seat")):
        runs = {}
        for name, run in (("A", a), ("B", b)):
            timeline = sorted(getattr(run, attr), key=lambda x: x[0])
            end = max(end_time_s(a), end_time_s(b))
            for oid, rows in state_runs(timeline, id_of, value_of, a.start_ns, end).items():
                runs[(oid, name)] = rows
        if not runs:
            panels.append(Panel(key, DIFF_TITLES[key], None, f"neither run has {attr}"))
            continue
        runs = dict(sorted(runs.items()))
        fig = go.Figure(state_bars(go, runs, lambda k_: f"{label} {k_[0]} {k_[1]}", colours))
        fig.update_layout(title=dict(text=DIFF_TITLES[key]), xaxis_title="time [s]",
                          height=max(300, 80 + 22 * len(runs)),
                          yaxis=dict(type="category", categoryorder="array",
                                     categoryarray=[f"{label} {k_[0]} {k_[1]}" for k_ in runs]))
        panels.append(Panel(key, DIFF_TITLES[key], fig))
    blocks = go.Figure()
    for name, run, colour in (("A", a, "#333333"), ("B", b, "#d62728")):
        d = [x for x in run.diagnostics if "block.total_s" in x]
        blocks.add_trace(go.Scatter(x=[int(x.get("block_index", n)) for n, x in enumerate(d)],
                                    y=[float(x["block.total_s"]) for x in d], mode="lines+markers", name=name,
                                    line=dict(color=colour)))
    blocks.update_layout(title=dict(text=DIFF_TITLES["diff-blocks"]), xaxis_title="block", yaxis_title="seconds",
                         height=360)
    panels.append(Panel("diff-blocks", DIFF_TITLES["diff-blocks"], blocks,
                        note="diagnostics are not deterministic: timings are shown, never compared"))
    return panels


def diff_report_html(a: ReportData, b: ReportData, report) -> str:
    panels = diff_panels(a, b, report.alignment)
    notes = "".join(f"<p class='note'>subsampled for the page: {escape(s)}</p>"
                    for s in dict.fromkeys(s for p in panels for s in p.subsampled))
    return build_page(f"scenevggt diff: {a.path.name} vs {b.path.name}", _items_html(report) + notes, panels,
                      summary_title="Out-of-tolerance items")
