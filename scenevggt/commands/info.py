"""`scenevggt info FILE.mcap`: channels (schema, count, rate, time range), calibration, metadata, warnings."""

from __future__ import annotations

import argparse
import json

HELP = "show what an MCAP holds: channels, rates, time range, calibration, metadata, and warnings"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE.mcap", help="an MCAP file (from any writer)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run(args: argparse.Namespace) -> int:
    from data_schemas.inspect import format_report, inspect_mcap

    report = inspect_mcap(args.file)
    if args.json:
        print(json.dumps(report.as_dict(), indent=2, sort_keys=True))
    else:
        print(format_report(report))
    return 0
