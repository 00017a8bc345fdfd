"""`scenevggt report`, `eval --html`, `diff --html`: one self-contained page, its content, and the demo's page in
a real headless Chromium (no console errors, no request, not blank, every panel drawn)."""

from __future__ import annotations

import base64
import gzip
import json
import re
from dataclasses import replace

import numpy as np
import pytest

from browser_check import chromium_path, visit
from replay_testkit import PLANTED_OFFSET, make_input, replay_to
from scenevggt.cli import main
from scenevggt.report import load_report_data, run_report_html
from scenevggt.report.data import ReportData
from scenevggt.report.figures import TITLES, Panel
from scenevggt.report.page import build_page, eager_factory, plotly_bundle
from scenevggt.report.subsample import MAX_MAP_POINTS_3D, MAX_MAP_POINTS_TOP, MAX_POSES, even_indices


def figures_of(page: str) -> dict[str, dict]:
    """The figures a page hands to Plotly, decoded as the page's loader does."""
    blob = re.search(r"id='figures-gz'>([^<]*)<", page).group(1)
    return {f["div"]: f["figure"] for f in json.loads(gzip.decompress(base64.b64decode(blob)))}


def decoded(array) -> np.ndarray:
    """Plotly's typed-array JSON ({dtype, bdata}) or a plain list, as numpy."""
    if isinstance(array, dict):
        return np.frombuffer(base64.b64decode(array["bdata"]), dtype=np.dtype(array["dtype"]))
    return np.asarray(array, dtype=np.float64)


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    rec = make_input(d / "in.mcap", frames=12, with_gt_objects=True)
    out = d / "out.mcap"
    replay_to(rec, out)
    return rec, out, d


def test_page_is_self_contained_deterministic_and_holds_every_panel(scripted):
    rec, out, d = scripted
    page = run_report_html(load_report_data(out, rec))
    assert page == run_report_html(load_report_data(out, rec))  # same run, same bytes
    # nothing to fetch: no external script, style, image or link; everything is inline
    assert not re.search(r"<script[^>]+src=|<link|<img|<iframe|url\(", page)
    figures = figures_of(page)
    assert sorted(figures) == sorted(f"plot-{k}" for k in TITLES)
    assert {f["layout"]["title"]["text"] for f in figures.values()} == set(TITLES.values())
    # the top view draws the estimate after eval's alignment (sim3 removes the planted constant offset)
    top = {t["name"]: t for t in figures["plot-trajectory-top"]["data"]}
    gt, est = top["ground truth"], top["estimate (sim3-aligned)"]
    np.testing.assert_allclose(decoded(est["x"]), decoded(gt["x"]), atol=1e-6)
    errors = {t["name"]: t for t in figures["plot-errors"]["data"]}
    assert decoded(errors["translation error [m]"]["y"]).max() < 1e-6
    # provenance and the headline metrics with their thresholds
    for text in ("out.mcap", "in.mcap", "weights digest", "code version", "free-seat precision (safety)",
                 "free-seat recall (usefulness)", "&gt;= 0.99", "configuration"):
        assert text in page, text


def test_the_page_carries_plotlys_own_bundle_with_only_its_factory_parenthesised():
    from plotly.offline import get_plotlyjs

    js = get_plotlyjs()
    carried = gzip.decompress(base64.b64decode(plotly_bundle())).decode()
    assert len(carried) == len(js) + 2  # two parentheses added, nothing else changed
    opened, closed = carried.index("this, (() => {") + 6, carried.rindex("})));") + 1
    assert carried[:opened] + carried[opened + 1:closed] + carried[closed + 1:] == js
    assert eager_factory("var x = 1;") == "var x = 1;"  # a bundle of another shape is left as it is


def test_without_ground_truth_the_panels_that_need_it_are_left_out_with_a_note(scripted):
    _, out, _ = scripted
    page = run_report_html(load_report_data(out))
    figures = figures_of(page)
    assert "plot-errors" not in figures and "plot-trajectory-top" in figures
    assert "no ground truth given" in page
    names = [t["name"] for t in figures["plot-trajectory-top"]["data"]]
    assert "estimate" in names and "ground truth" not in names
    est = next(t for t in figures["plot-trajectory-top"]["data"] if t["name"] == "estimate")
    assert decoded(est["x"])[0] == pytest.approx(PLANTED_OFFSET[0], abs=1e-9)  # unaligned: gt_pose(0) + offset
    # a run without a segmenter or diagnostics: those panels are left out, each with its reason
    bare = run_report_html(replace(load_report_data(out), objects=[], events=[], seats=[], diagnostics=[]))
    assert sorted(figures_of(bare)) == ["plot-trajectory-3d", "plot-trajectory-top"]
    for reason in ("no object states (no segmenter)", "no seat answers (no segmenter)", "no diagnostics channel"):
        assert reason in bare


def test_blocks_whose_tracking_failed_are_shaded_and_labelled_once(scripted):
    rec, out, _ = scripted
    data = load_report_data(out, rec)
    counts = [0, 1, 1, 3] + [3] * (len(data.diagnostics) - 4)  # cumulative: grew in blocks 1 and 3
    data = replace(data, diagnostics=[dict(d, **{"geometry.odometry_failures": c})
                                      for d, c in zip(data.diagnostics, counts)])
    figure = figures_of(run_report_html(data))["plot-errors"]
    shapes = figure["layout"]["shapes"]
    assert len(shapes) == 2  # the two blocks
    assert {a["text"] for a in figure["layout"]["annotations"]} == {"tracking failed"}  # not Plotly's "new text"


def test_big_runs_are_subsampled_and_say_so(scripted):
    _, out, _ = scripted
    small = load_report_data(out)
    n, m = 5000, 200_000  # both past the limits (benchmarks/report_speed.py measures 10 000 / 1 M)
    rng = np.random.default_rng(0)
    big = ReportData(small.path, None, small.replay, small.start_ns, np.arange(n) / 30.0,
                     np.cumsum(rng.normal(0, 0.01, (n, 3)), 0), rng.uniform(-3, 3, (m, 3)).astype(np.float32),
                     rng.integers(0, 255, (m, 3), dtype=np.uint8), small.objects, small.events, small.seats,
                     small.diagnostics, note_no_gt=small.note_no_gt)
    page = run_report_html(big)
    assert len(page) < 15e6
    assert f"{MAX_POSES} of {n} poses" in page
    # the map is subsampled more in the top view (drawn in the first view) than in the 3-D view, and each panel
    # says so above its figure (as well as the summary)
    for key, limit, where in (("trajectory-top", MAX_MAP_POINTS_TOP, "top view"),
                              ("trajectory-3d", MAX_MAP_POINTS_3D, "3-D view")):
        note = f"{limit} of {m} map points in the {where} (evenly spaced)"
        assert re.search(f"<section id='{key}'><p class='note'>[^<]*{re.escape(note)}", page), note
        assert page.count(note) == 2  # the panel's note and the summary's
        trace = next(t for t in figures_of(page)[f"plot-{key}"]["data"] if t["name"] == "map points")
        assert len(decoded(trace["x"])) == limit
        colours = trace["marker"]["color"]  # each point in its own colour
        assert len(colours) == limit and colours[-1] == "rgb({},{},{})".format(*big.map_colors[-1])
    assert MAX_MAP_POINTS_TOP < MAX_MAP_POINTS_3D
    idx = even_indices(n, 50)
    assert idx[0] == 0 and idx[-1] == n - 1 and len(idx) == 50 and np.all(np.diff(idx) > 0)


def test_cli_report_eval_html_diff_html_and_errors(scripted, tmp_path, capsys):
    rec, out, _ = scripted
    page = tmp_path / "r.html"
    assert main(["report", str(out), "--gt", str(rec), "-o", str(page)]) == 0
    assert f"report: {page}" in capsys.readouterr().out
    assert main(["report", str(out), "-o", str(page)]) == 2  # exists
    assert "already exists" in capsys.readouterr().err
    assert main(["report", str(rec), "-o", str(tmp_path / "x.html")]) == 2  # an input, not a replay output
    assert "no estimated poses" in capsys.readouterr().err and not (tmp_path / "x.html").exists()
    assert main(["eval", str(out), "--gt", str(rec), "--html", str(tmp_path / "e.html")]) == 0
    assert figures_of((tmp_path / "e.html").read_text()).keys() == figures_of(page.read_text()).keys()
    from scenevggt.eval.trajectory_io import load_trajectory, write_tum

    gt_txt, est_txt = tmp_path / "gt.txt", tmp_path / "est.txt"
    write_tum(gt_txt, load_trajectory(rec, "gt"))
    write_tum(est_txt, load_trajectory(out, "raw"))
    assert main(["report", str(out), "--gt", str(gt_txt), "-o", str(tmp_path / "t.html")]) == 0  # TUM ground truth
    assert "plot-errors" in figures_of((tmp_path / "t.html").read_text())
    assert main(["eval", str(est_txt), "--gt", str(gt_txt), "--html", str(tmp_path / "n.html")]) == 2
    assert "not an MCAP file" in capsys.readouterr().err and not (tmp_path / "n.html").exists()
    other = tmp_path / "other.mcap"
    replay_to(rec, other, pipeline=None, block_size=3)  # other block boundaries: objects / seats differ
    diff_page = tmp_path / "d.html"
    rc = main(["diff", str(out), str(other), "--html", str(diff_page)])
    text = diff_page.read_text()
    assert rc == 1 and "DIFFERENT (outside tolerance)" in text and "<td>DIFF</td>" in text
    figures = figures_of(text)
    assert "plot-diff-top" in figures and "plot-diff-distance" in figures
    names = [t["name"] for t in figures["plot-diff-top"]["data"]]
    assert "A" in names and "B" in names


@pytest.fixture(scope="module")
def browser():
    if chromium_path() is None:
        pytest.fail("chromium not found: install Debian's chromium (README, test setup)")
    return visit


def test_browser_checks_catch_planted_faults(browser, tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text("<html><body><img src='http://127.0.0.1:9/x.png'><script>console.error('planted');"
                   "document.body.dataset.rendered='ok'</script></body></html>")
    v = browser(bad, tmp_path, timeout_s=30)
    assert v.console_errors and any("127.0.0.1:9" in u for u in v.requests)
    assert v.pixel_std < 1.0 and v.plot_titles == []  # a blank page is seen as blank


def test_demo_report_in_headless_chromium(browser, tmp_path_factory, record_property):
    d = tmp_path_factory.mktemp("demo_report")
    out = d / "demo.mcap"
    assert main(["demo", "-o", str(out), "--frames", "45", "--width", "160", "--height", "120", "--no-progress"]) == 0
    page = d / "demo.html"
    assert main(["report", str(out), "--gt", str(d / "demo.input.mcap"), "-o", str(page)]) == 0
    v = browser(page, d)
    print(f"report screenshot: {v.screenshot}")
    record_property("artifact", str(v.screenshot))  # listed at the end of the run (tests/conftest.py)
    assert v.console_errors == [] and v.requests == [] and v.rendered == "ok"
    assert sorted(v.plot_titles) == sorted(TITLES.values())  # every panel drawn by Plotly, once scrolled to
    # the first view is drawn before the rest: the last panel is far below the (2400 px) window at first
    assert "plot-trajectory-top" in v.drawn_at_first and "plot-diagnostics" not in v.drawn_at_first
    assert v.section_ids[0] == "summary"
    assert v.pixel_std > 10 and v.distinct_colours > 200, (v.pixel_std, v.distinct_colours)


def test_figures_are_drawn_when_scrolled_to_and_a_failing_one_is_caught(browser, tmp_path):
    """Only the figures in the first view are drawn on load; the others as they are scrolled to; a figure that
    fails (here: a typed array of an unknown dtype, which Plotly rejects) is reported as an error when it is reached."""
    def figure(title):
        return {"data": [{"type": "scatter", "x": [0, 1, 2], "y": [0, 1, 0]}],
                "layout": {"title": {"text": title}, "height": 300}}

    spacer = "<div style='height:3000px'></div>"  # pushes the next panel far below a 900 px window
    panels = [Panel("first", "first", figure("first"), html=spacer), Panel("below", "below", figure("below"),
                                                                             html=spacer),
              Panel("broken", "broken", {"data": [{"type": "scatter", "x": {"dtype": "zz", "bdata": "AAAA"}, "y": [1]}],
                                         "layout": {"height": 300}})]
    page = tmp_path / "lazy.html"
    page.write_text(build_page("lazy", "<p>summary</p>", panels))
    v = browser(page, tmp_path, timeout_s=120, height=900)
    assert v.drawn_at_first == ["plot-first"] and v.plots == ["plot-first", "plot-below", "plot-broken"]
    assert v.plot_titles == ["first", "below"]  # drawn once scrolled to
    assert v.rendered == "error" and any("dtype" in e for e in v.console_errors) and v.requests == []


def test_printing_draws_every_figure_not_yet_scrolled_to(browser, tmp_path):
    """A page printed before it was scrolled through would print empty boxes: print media draws them all."""
    def figure(title):
        return {"data": [{"type": "scatter", "x": [0, 1, 2], "y": [0, 1, 0]}],
                "layout": {"title": {"text": title}, "height": 300}}

    spacer = "<div style='height:3000px'></div>"
    panels = [Panel(name, name, figure(name), html=spacer) for name in ("first", "second", "third")]
    page = tmp_path / "print.html"
    page.write_text(build_page("print", "<p>summary</p>", panels))
    v = browser(page, tmp_path, timeout_s=120, height=900, scroll=False, print_media=True)
    assert v.drawn_at_first == ["plot-first"]
    assert sorted(v.drawn_after_print) == ["plot-first", "plot-second", "plot-third"]
    assert v.plot_titles == ["first", "second", "third"] and v.console_errors == [] and v.requests == []
