"""`scenevggt report OUT.mcap [--gt IN.mcap] -o report.html`: one self-contained HTML page for a run."""

from __future__ import annotations

import argparse

HELP = "write one self-contained HTML page for a replay output (trajectory, map, errors, objects, seats, diagnostics)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("output", help="replay output .mcap")
    parser.add_argument("--gt", metavar="IN.mcap", help="the input recording, for ground truth (optional)")
    parser.add_argument("-o", "--html", required=True, metavar="report.html", help="the page to write")
    parser.add_argument("--force", action="store_true", help="overwrite an existing page")


def run(args: argparse.Namespace) -> int:
    import time

    from scenevggt.report import write_run_report

    t0 = time.perf_counter()
    path = write_run_report(args.output, args.html, args.gt, force=args.force)
    print(f"report: {path} ({path.stat().st_size / 1e6:.2f} MB, {time.perf_counter() - t0:.1f} s)")
    return 0
