"""`scenevggt recover BROKEN.mcap -o FIXED.mcap`: rescue every complete chunk of a truncated recording."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "rebuild a readable, indexed MCAP from a truncated one (e.g. a crashed recording's .partial)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("broken", type=Path, metavar="BROKEN.mcap", help="truncated / damaged MCAP")
    parser.add_argument("-o", "--output", type=Path,
                        help="fixed .mcap to write (default for X.mcap.partial: X.mcap)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")
    parser.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4")


def run(args: argparse.Namespace) -> int:
    from recorders.recover import recover
    from recorders.session import PARTIAL_SUFFIX
    from scenevggt.errors import ConfigError

    output = args.output
    if output is None:
        name = str(args.broken)
        if not name.endswith(PARTIAL_SUFFIX):
            raise ConfigError(f"{args.broken}: give the output with -o (only a {PARTIAL_SUFFIX} file has a default)")
        output = Path(name[: -len(PARTIAL_SUFFIX)])
    report = recover(args.broken, output, force=args.force, compression=args.compression)
    print(report.text(), file=sys.stderr)
    return 0
