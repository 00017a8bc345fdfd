"""How big is a run's report page, and how long does writing it take?

    python benchmarks/report_speed.py [--cases 3000:300,10000:100] [--browser] [--json out.json]

Each case FRAMES:POINTS renders a small recording (32x24 colour + depth + GT poses + GT objects/seats) of
FRAMES frames, replays it through the tests' scripted pipeline (GT poses with a planted offset, POINTS map
points per frame, scripted objects and seats: every output channel a real run has, in blocks of 10
frames), then times, in a fresh process each (imports and Plotly's bundle included, no warm cache):
- baseline: `scenevggt eval OUT --gt IN` (the evaluation the report also needs);
- `scenevggt report OUT --gt IN -o page.html`: wall and CPU seconds from that same run, and the page size.
With --browser also the time from opening the page in headless Chromium to every figure drawn
(software WebGL on this CPU-only machine: an upper bound for a desktop browser).
Targets: 3000 frames -> page < 5 MB, written in < 10 s on 2 cores; 10 000 frames / 1 M points -> < 15 MB.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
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


def timed(argv: list[str]) -> tuple[float, float]:
    """(wall s, CPU s) of one fresh process, from the same run."""
    cpu, start = _cpu_children(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "scenevggt.cli", *argv], check=True, stdout=subprocess.DEVNULL, cwd=ROOT,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    return time.perf_counter() - start, _cpu_children() - cpu


def make_run(d: Path, frames: int, points: int) -> tuple[Path, Path]:
    from replay_testkit import ScriptedPipeline, make_input, replay_to

    rec = make_input(d / f"in{frames}.mcap", frames=frames, with_gt_objects=True)
    out = d / f"out{frames}.mcap"
    replay_to(rec, out, block_size=10, pipeline=ScriptedPipeline(10, points_per_frame=points))
    return rec, out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default="3000:300,10000:100", help="FRAMES:POINTS_PER_FRAME, comma-separated")
    p.add_argument("--browser", action="store_true", help="also time drawing the page in headless Chromium")
    p.add_argument("--json", type=Path, help="also write the results here")
    args = p.parse_args(argv)
    set_progress(False)
    rows = []
    with tempfile.TemporaryDirectory(prefix="report_speed_") as tmp:
        d = Path(tmp)
        for case in args.cases.split(","):
            frames, points = (int(v) for v in case.split(":"))
            t0 = time.perf_counter()
            rec, out = make_run(d, frames, points)
            made = time.perf_counter() - t0
            eval_wall, eval_cpu = timed(["eval", str(out), "--gt", str(rec)])
            page = d / f"report{frames}.html"
            wall, cpu = timed(["report", str(out), "--gt", str(rec), "-o", str(page)])
            row = {"frames": frames, "map_points": frames * points, "output_MB": out.stat().st_size / 1e6,
                   "make_run_s": made, "eval_wall_s": eval_wall, "eval_cpu_s": eval_cpu, "report_wall_s": wall,
                   "report_cpu_s": cpu, "page_MB": page.stat().st_size / 1e6}
            if args.browser:
                from browser_check import visit

                v = visit(page, d)
                row.update(browser_draw_s=v.seconds, console_errors=len(v.console_errors), requests=len(v.requests))
            rows.append(row)
    print(f"report page size and write time; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
          f"(fresh process per row: imports, Plotly's bundle and reading the MCAPs included)")
    head = (f"{'frames':>7}{'points':>9}{'out MB':>8}{'eval s':>8}{'eval CPU':>9}{'report s':>9}{'rep CPU':>8}"
            f"{'page MB':>8}")
    print(head + (f"{'draw s':>8}" if args.browser else ""))
    for r in rows:
        print(f"{r['frames']:>7}{r['map_points']:>9}{r['output_MB']:>8.1f}{r['eval_wall_s']:>8.2f}"
              f"{r['eval_cpu_s']:>9.2f}{r['report_wall_s']:>9.2f}{r['report_cpu_s']:>8.2f}{r['page_MB']:>8.2f}"
              + (f"{r['browser_draw_s']:>8.2f}" if args.browser else ""))
    targets = {}
    for r in rows:
        if r["frames"] == 3000:
            targets["3000 frames: page < 5 MB"] = r["page_MB"] < 5
            targets["3000 frames: written < 10 s"] = r["report_wall_s"] < 10
        if r["frames"] >= 10000 and r["map_points"] >= 1_000_000:
            targets["10k frames / 1M points: page < 15 MB"] = r["page_MB"] < 15
    print("targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in targets.items()))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"rows": rows, "targets": targets, "load_average": os.getloadavg()},
                                        indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
