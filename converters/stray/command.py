"""`scenevggt convert stray SRC -o OUT.mcap`."""

from __future__ import annotations

import argparse
import sys

HELP = "Stray Scanner capture folder (rgb.mp4, depth/, confidence/, odometry.csv, imu.csv) -> MCAP"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="SRC", help="the capture folder (named after a hash, e.g. 71de12f9)")
    parser.add_argument("--jpeg-quality", type=int, default=95,
                        help="JPEG quality for the colour frames decoded from rgb.mp4 (default 95)")
    parser.add_argument("--quaternion", choices=["auto", "opencv", "arkit"], default="auto",
                        help="camera axes of odometry.csv's quaternions (auto: raw ARKit only for the header-less "
                             "pre-release layout without .npy depth, written before 2021-02-27)")
    parser.add_argument("--imu-unit", choices=["auto", "g", "m/s2"], default="auto",
                        help="accelerometer unit of imu.csv (auto: from the median |a|, ~1 = g, ~9.8 = m/s^2)")


def run(args: argparse.Namespace) -> int:
    from converters.stray.convert import convert_stray

    report = convert_stray(args.source, args.output, force=args.force, compression=args.compression,
                           verify=not args.no_verify, jpeg_quality=args.jpeg_quality, quaternion=args.quaternion,
                           imu_unit=args.imu_unit)
    print(report.text(), file=sys.stdout)
    return 0
