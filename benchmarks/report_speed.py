"""How big is a run's report page, and how long does writing it take?

    python benchmarks/report_speed.py [--cases 3000:300,10000:100] [--browser [--visits 3] [--window 1280x900]]
                                      [--baseline-code DIR] [--work DIR] [--json benchmarks/results/report_speed.json]

Each case FRAMES:POINTS renders a small recording (32x24 colour + depth + GT poses + GT objects/seats) of
FRAMES frames, replays it through the tests' scripted pipeline (GT poses with a planted offset, POINTS map
points per frame, scripted objects and seats: every output channel a real run has, in blocks of 10
frames), then times, in a fresh process each (imports and Plotly's bundle included, no warm cache):
- baseline: `scenevggt eval OUT --gt IN` (the evaluation the report also needs);
- `scenevggt report OUT --gt IN -o page.html`: wall and CPU seconds from that same run, and the page size.
With --browser, each page is opened --visits times in headless Chromium (a fresh profile each time, in a
window of --window pixels) and the medians are kept of: the time from navigation to the first view drawn
(every figure within the window, body[data-rendered]: what "renders" means for a user), and the time until
every figure is drawn, scrolling to each in turn (figures are drawn as they come near the window), each with
the CPU seconds the browser's processes spent (less swayed by the machine's other jobs than wall time). Software
WebGL on this CPU-only machine: an upper bound for a desktop browser. With --baseline-code DIR (another
checkout, e.g. main) that tree's `scenevggt report` writes the same run's page too, and the browser times both,
visits interleaved, so before and after share the machine's load.
Targets: 3000 frames -> page < 5 MB, written in < 10 s on 2 cores; 10 000 frames / 1 M points -> < 15 MB,
rendered in < 3 s.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from converters.progress import set_progress  # noqa: E402


def _cpu_children() -> float:
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def timed(argv: list[str], code: Path = ROOT) -> tuple[float, float]:
    """(wall s, CPU s) of one fresh process of the scenevggt in `code`, from the same run."""
    cpu, start = _cpu_children(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "scenevggt.cli", *argv], check=True, stdout=subprocess.DEVNULL, cwd=code,
                   env={**os.environ, "PYTHONPATH": str(code)})
    return time.perf_counter() - start, _cpu_children() - cpu


def browser_times(pages: dict[str, Path], d: Path, visits: int, window: tuple[int, int]) -> dict[str, dict]:
    """Per page: median first-view and all-drawn seconds over `visits` visits, the pages' visits interleaved.
    The baseline (an older page that draws every figure before it says "rendered") is not scrolled."""
    from browser_check import visit

    seen: dict[str, list] = {name: [] for name in pages}
    for _ in range(visits):
        for name, page in pages.items():
            seen[name].append(visit(page, d, timeout_s=300, width=window[0], height=window[1],
                                    scroll=name != "baseline"))
    out = {}
    for name, vs in seen.items():
        out[name] = {"first_view_s": statistics.median(v.seconds for v in vs),
                     "all_drawn_s": statistics.median(v.all_seconds or v.seconds for v in vs),
                     # CPU of the browser's processes: what the page costs, less swayed by the machine's other jobs
                     "first_view_cpu_s": statistics.median(v.cpu_seconds for v in vs),
                     "all_drawn_cpu_s": statistics.median(v.all_cpu_seconds or v.cpu_seconds for v in vs),
                     "first_view_runs_s": [v.seconds for v in vs], "all_drawn_runs_s": [v.all_seconds for v in vs],
                     "drawn_at_first": vs[0].plots if name == "baseline" else vs[0].drawn_at_first,
                     "console_errors": max(len(v.console_errors) for v in vs),
                     "requests": max(len(v.requests) for v in vs), "titles_drawn": len(vs[0].plot_titles)}
    return out


def make_run(d: Path, frames: int, points: int) -> tuple[Path, Path]:
    """The recording and its replay output; kept ones in `d` (from an earlier --work run) are used again."""
    from replay_testkit import ScriptedPipeline, make_input, replay_to

    rec, out = d / f"in{frames}-{points}.mcap", d / f"out{frames}-{points}.mcap"
    if rec.exists() and out.exists():
        return rec, out
    make_input(rec, frames=frames, with_gt_objects=True)
    replay_to(rec, out, block_size=10, pipeline=ScriptedPipeline(10, points_per_frame=points))
    return rec, out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default="3000:300,10000:100", help="FRAMES:POINTS_PER_FRAME, comma-separated")
    p.add_argument("--browser", action="store_true", help="also time drawing the page in headless Chromium")
    p.add_argument("--visits", type=int, default=3, help="browser visits per page (the median is kept)")
    p.add_argument("--window", default="1280x900", help="browser window WIDTHxHEIGHT in pixels")
    p.add_argument("--baseline-code", type=Path, help="another checkout whose report is measured beside this one")
    p.add_argument("--work", type=Path, help="keep the runs in this folder and use them again next time (else a tmp dir)")
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "report_speed.json",
                   help="where the results go (default: %(default)s)")
    args = p.parse_args(argv)
    window = tuple(int(v) for v in args.window.split("x"))
    set_progress(False)
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="report_speed_") as tmp:
        d = args.work or Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        for case in args.cases.split(","):
            frames, points = (int(v) for v in case.split(":"))
            t0 = time.perf_counter()
            rec, out = make_run(d, frames, points)
            made = time.perf_counter() - t0
            eval_wall, eval_cpu = timed(["eval", str(out), "--gt", str(rec)])
            codes = {"this tree": ROOT} | ({"baseline": args.baseline_code.resolve()} if args.baseline_code else {})
            pages = {}
            for name, code in codes.items():
                page = pages[name] = d / f"report{frames}-{'base' if name == 'baseline' else 'new'}.html"
                wall, cpu = timed(["report", str(out), "--gt", str(rec), "-o", str(page), "--force"], code)
                rows.append({"code": name, "code_dir": str(code), "frames": frames, "map_points": frames * points,
                             "output_MB": out.stat().st_size / 1e6, "make_run_s": made, "eval_wall_s": eval_wall,
                             "eval_cpu_s": eval_cpu, "report_wall_s": wall, "report_cpu_s": cpu,
                             "page_MB": page.stat().st_size / 1e6})
            if args.browser:
                for name, times in browser_times(pages, d, args.visits, window).items():
                    next(r for r in rows if r["code"] == name and r["frames"] == frames).update(times)
    load_after = os.getloadavg()
    print(f"report page size and write time; load average {load_before[0]:.1f} before, {load_after[0]:.1f} after, "
          f"on {os.cpu_count()} cores (fresh process per row: imports, Plotly's bundle and reading the MCAPs included)")
    if args.browser:
        print(f"browser: headless Chromium, software WebGL, window {args.window}, "
              f"median of {args.visits} visits (first view: figures in the window drawn; all: every figure drawn)")
    head = (f"{'code':>10}{'frames':>7}{'points':>9}{'out MB':>8}{'eval s':>8}{'eval CPU':>9}{'report s':>9}"
            f"{'rep CPU':>8}{'page MB':>8}")
    print(head + (f"{'first s':>8}{'CPU':>6}{'all s':>7}{'CPU':>6}{'errors':>7}{'reqs':>5}" if args.browser else ""))
    for r in rows:
        print(f"{r['code']:>10}{r['frames']:>7}{r['map_points']:>9}{r['output_MB']:>8.1f}{r['eval_wall_s']:>8.2f}"
              f"{r['eval_cpu_s']:>9.2f}{r['report_wall_s']:>9.2f}{r['report_cpu_s']:>8.2f}{r['page_MB']:>8.2f}"
              + (f"{r['first_view_s']:>8.2f}{r['first_view_cpu_s']:>6.2f}{r['all_drawn_s']:>7.2f}"
                 f"{r['all_drawn_cpu_s']:>6.2f}{r['console_errors']:>7}{r['requests']:>5}"
                 if args.browser else ""))
    targets = {}
    for r in (r for r in rows if r["code"] == "this tree"):
        if r["frames"] == 3000:
            targets["3000 frames: page < 5 MB"] = r["page_MB"] < 5
            targets["3000 frames: written < 10 s"] = r["report_wall_s"] < 10
        if r["frames"] >= 10000 and r["map_points"] >= 1_000_000:
            targets["10k frames / 1M points: page < 15 MB"] = r["page_MB"] < 15
            if args.browser:
                targets["10k frames / 1M points: rendered < 3 s"] = r["first_view_s"] < 3
    print("targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in targets.items()))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"rows": rows, "targets": targets, "load_average_before": load_before,
                                     "load_average_after": load_after, "window": args.window,
                                     "visits": args.visits}, indent=2) + "\n")
    print(f"results: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
