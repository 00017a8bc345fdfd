"""`scenevggt convert tum SRC -o OUT.mcap`: a TUM RGB-D sequence folder (the .tgz release) to MCAP."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "TUM RGB-D sequence folder (rgb.txt, depth.txt, groundtruth.txt, accelerometer.txt) to MCAP"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .cameras import CAMERA_CHOICES, TUM_READOUT_S
    from .convert import DEFAULT_MAX_DT_S, DEPTH_FACTOR

    parser.add_argument("src", metavar="SRC", help="sequence folder, e.g. rgbd_dataset_freiburg1_xyz")
    parser.add_argument("--max-dt", type=float, default=DEFAULT_MAX_DT_S, metavar="S",
                        help=f"colour-depth pairing tolerance in seconds (default {DEFAULT_MAX_DT_S}, as associate.py)")
    parser.add_argument("--drop-unpaired", action="store_true",
                        help="drop colour frames without a depth partner (default: keep them colour-only)")
    parser.add_argument("--camera", choices=CAMERA_CHOICES, default=None,
                        help="TUM intrinsics set (default: from the sequence name, e.g. freiburg1 -> fr1; "
                             "otherwise ros, a guess)")
    parser.add_argument("--intrinsics", metavar="FX,FY,CX,CY[,W,H]", default=None,
                        help="your camera's colour intrinsics in pixels (depth is taken as registered to colour)")
    parser.add_argument("--calibration", metavar="FILE", type=Path, default=None,
                        help="your camera's calibration: OpenCV FileStorage or ROS camera_info YAML (as `record`)")
    parser.add_argument("--depth-scale", type=float, default=DEPTH_FACTOR, metavar="S",
                        help=f"depth PNG units per metre (default {DEPTH_FACTOR:g}, TUM; 1000 for millimetres, "
                             f"e.g. RealSense / Azure Kinect)")
    parser.add_argument("--fps", type=float, default=None, metavar="N",
                        help="number the rgb.txt / depth.txt rows at N frames per second instead of reading their "
                             "first column (for folders that list per-frame intervals instead of times)")
    parser.add_argument("--readout-ms", type=float, default=None, metavar="MS",
                        help="the colour camera's rolling-shutter readout, first row to last, in milliseconds (0: a "
                             f"global shutter; default: {TUM_READOUT_S * 1000:g} for the TUM cameras fr1/fr2/fr3, 0 for "
                             f"any other)")
    parser.add_argument("--workers", type=int, default=None, help="threads for reading images (default: all cores)")


def _announce(line: str) -> None:
    """The intrinsics in use go to stdout with the report; warnings to stderr."""
    print(line, file=sys.stderr if line.startswith("WARNING") else sys.stdout, flush=True)


def run(args: argparse.Namespace) -> int:
    from .convert import TumOptions, convert_tum

    options = TumOptions(max_dt_s=args.max_dt, drop_unpaired=args.drop_unpaired, camera=args.camera,
                         verify=not args.no_verify, compression=args.compression, force=args.force,
                         workers=args.workers, depth_scale=args.depth_scale, intrinsics=args.intrinsics,
                         calibration=args.calibration, fps=args.fps,
                         readout_s=None if args.readout_ms is None else args.readout_ms / 1000)
    report = convert_tum(Path(args.src), Path(args.output), options,
                         announce=_announce)
    print(report.text())
    return 0
