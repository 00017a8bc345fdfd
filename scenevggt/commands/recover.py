"""`scenevggt recover BROKEN.mcap -o FIXED.mcap`: rescue every complete chunk of a truncated recording."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "rebuild a readable, indexed MCAP from a truncated one (e.g. a crashed recording's .partial)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("broken", type=Path, metavar="BROKEN.mcap", help="truncated / damaged MCAP")
    parser.add_argument("-o", "--output", type=Path,
                        help="fixed .mcap to write (default: X.mcap for X.mcap.partial, X.recovered.mcap for X.mcap)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")
    parser.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                        help="MCAP chunk compression of the rebuilt file (default lz4: fast; zstd: smaller)")


def default_output(broken: Path) -> Path:
    """X.mcap.partial -> X.mcap (what the recorder meant to write); anything else -> X.recovered.mcap beside it."""
    from recorders.session import PARTIAL_SUFFIX

    name = broken.name
    if name.endswith(PARTIAL_SUFFIX) and len(name) > len(PARTIAL_SUFFIX):
        return broken.with_name(name[: -len(PARTIAL_SUFFIX)])
    stem = name[: -len(".mcap")] if name.lower().endswith(".mcap") else name
    return broken.with_name(f"{stem}.recovered.mcap")


def run(args: argparse.Namespace) -> int:
    from recorders.recover import recover

    output = args.output if args.output is not None else default_output(args.broken)
    report = recover(args.broken, output, force=args.force, compression=args.compression)
    print(report.text())  # the result, like every other command's report: stdout
    return 0
