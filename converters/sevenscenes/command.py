"""`scenevggt convert 7scenes SRC -o OUT.mcap`: one Microsoft 7-Scenes sequence to MCAP."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "Microsoft 7-Scenes sequence (seq-XX/frame-XXXXXX.color|depth|pose) to MCAP"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("src", metavar="SRC", help="a seq-XX folder, or a scene folder with --sequence")
    parser.add_argument("--sequence", default=None, metavar="N",
                        help="sequence in a scene folder: 1, 01 or seq-01")
    parser.add_argument("--intrinsics", default=None, metavar="FILE|fx,fy,cx,cy",
                        help="camera intrinsics for colour and depth (default 585,585,320,240)")
    parser.add_argument("--workers", type=int, default=None, help="threads for reading images (default: all cores)")


def run(args: argparse.Namespace) -> int:
    from .convert import SevenScenesOptions, convert_sevenscenes

    options = SevenScenesOptions(sequence=args.sequence, intrinsics=args.intrinsics, verify=not args.no_verify,
                                 compression=args.compression, force=args.force, workers=args.workers)
    report = convert_sevenscenes(Path(args.src), Path(args.output), options)
    print(report.text())
    return 0
