"""`scenevggt convert record3d FILE.r3d -o OUT.mcap`."""

from __future__ import annotations

import argparse

HELP = "Record3D .r3d file (zip: metadata, rgbd/<i>.jpg, LZFSE depth and confidence) -> MCAP"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="FILE.r3d", help="the .r3d file exported by Record3D")


def run(args: argparse.Namespace) -> int:
    from converters.record3d.convert import convert_record3d

    report = convert_record3d(args.source, args.output, force=args.force, compression=args.compression,
                              verify=not args.no_verify)
    print(report.text())
    return 0
