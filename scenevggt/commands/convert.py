"""`scenevggt convert FORMAT SRC -o OUT.mcap`: each format's module lives in `converters.<name>.command`."""

from __future__ import annotations

import argparse
import importlib

HELP = "convert a dataset (TUM RGB-D, 7-Scenes, Stray Scanner, Record3D, ROS bag) to MCAP"

FORMATS = {
    "tum": "converters.tum.command",
    "7scenes": "converters.sevenscenes.command",
    "stray": "converters.stray.command",
    "record3d": "converters.record3d.command",
    "rosbag": "converters.rosbag.command",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="format", metavar="FORMAT", required=True)
    for name, module_name in FORMATS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        # a format may declare OUTPUT_OPTIONAL (rosbag: `--list` needs no output) and then checks -o itself
        p.add_argument("-o", "--output", required=not getattr(module, "OUTPUT_OPTIONAL", False),
                       help="output .mcap file")
        p.add_argument("--force", action="store_true", help="overwrite an existing output")
        p.add_argument("--no-verify", action="store_true", help="skip decoding every image to prove it valid")
        p.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                       help="MCAP chunk compression (default lz4: fast; zstd: smaller)")
        module.add_arguments(p)
        p.set_defaults(_convert=module.run, _name=f"convert {name}")


def run(args: argparse.Namespace) -> int:
    return args._convert(args)
