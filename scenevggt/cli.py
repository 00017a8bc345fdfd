"""`scenevggt` console script: argument parsing only; each subcommand lives in `scenevggt.commands.<name>`.

A command module defines `HELP`, `add_arguments(parser)` and `run(args) -> int`. User errors
(`ScenevggtError`) become one line on stderr and exit code 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from scenevggt import __version__
from scenevggt.errors import ScenevggtError

DESCRIPTION = ("Record, convert and deterministically replay RGB(-D) sessions as MCAP, and run SceneVGGT "
               "semantic SLAM on them.")

COMMANDS = ["demo", "synth", "convert", "info", "replay", "diff", "eval", "regress", "segment", "seats", "record",
            "recover", "live"]
COMMANDS.append("batch")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scenevggt", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"scenevggt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"scenevggt.commands.{name}")
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except ScenevggtError as exc:
        print(f"scenevggt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"scenevggt {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
