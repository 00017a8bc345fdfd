"""`scenevggt seats OUT.mcap [--at T]`: the free-seat answer of a replay output, as a person would want it."""

from __future__ import annotations

import argparse
import math

HELP = "print a replay output's free-seat answer (e.g. 'free chair 2.3 m ahead, 20 deg left')"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="OUT.mcap", help="a replay output with a seats channel")
    parser.add_argument("--at", type=float, default=None, metavar="T",
                        help="seconds from the start of the file (default: the last answer)")
    parser.add_argument("--at-ns", type=int, default=None, metavar="NS", help="absolute log time in nanoseconds")


def run(args: argparse.Namespace) -> int:
    from scenevggt.eval.seat_answers_file import answer_at, format_answer

    if args.at is not None and not math.isfinite(args.at):
        from scenevggt.errors import ConfigError

        raise ConfigError(f"--at must be a finite time in seconds, got {args.at}")
    answer = answer_at(args.file, at_s=args.at, at_ns=args.at_ns)
    print(format_answer(answer))
    return 0
