"""`scenevggt convert tum SRC -o OUT.mcap`: a TUM RGB-D sequence folder (the .tgz release) to MCAP."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "TUM RGB-D sequence folder (rgb.txt, depth.txt, groundtruth.txt, accelerometer.txt) to MCAP"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .cameras import CAMERA_CHOICES
    from .convert import DEFAULT_MAX_DT_S

    parser.add_argument("src", metavar="SRC", help="sequence folder, e.g. rgbd_dataset_freiburg1_xyz")
    parser.add_argument("--max-dt", type=float, default=DEFAULT_MAX_DT_S, metavar="S",
                        help=f"colour-depth pairing tolerance in seconds (default {DEFAULT_MAX_DT_S}, as associate.py)")
    parser.add_argument("--drop-unpaired", action="store_true",
                        help="drop colour frames without a depth partner (default: keep them colour-only)")
    parser.add_argument("--camera", choices=CAMERA_CHOICES, default=None,
                        help="colour intrinsics set (default: from the sequence name, e.g. freiburg1 -> fr1)")
    parser.add_argument("--workers", type=int, default=None, help="threads for reading images (default: all cores)")


def run(args: argparse.Namespace) -> int:
    from .convert import TumOptions, convert_tum

    options = TumOptions(max_dt_s=args.max_dt, drop_unpaired=args.drop_unpaired, camera=args.camera,
                         verify=not args.no_verify, compression=args.compression, force=args.force,
                         workers=args.workers)
    report = convert_tum(Path(args.src), Path(args.output), options)
    print(report.text())
    return 0
