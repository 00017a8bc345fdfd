"""`scenevggt segment IN.mcap -o OUT.mcap --segmenter yolo`: run a segmenter once, store its masks as a channel.

The output is the input (every channel copied, message by message, same times) plus the instance image
(mono16, frame-local ids 1..N) and the instance-class table per colour frame. A later replay with
`--segmenter recorded` then reads those masks: fast, and the same every time.
"""

from __future__ import annotations

import argparse
import sys

HELP = "run an instance segmenter (YOLO) once over a recording and store its masks as an instance channel"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN.mcap", help="recording to segment")
    parser.add_argument("-o", "--output", required=True, metavar="OUT.mcap", help="where to write the copy with masks")
    parser.add_argument("--segmenter", choices=["yolo", "recorded"], default="yolo",
                        help="yolo (Ultralytics, optional extra) or recorded (re-derive from the input's masks)")
    parser.add_argument("--weights", default=None, help="YOLO weights: local .pt path, or a name Ultralytics "
                                                         "downloads when online (default yolov9e-seg.pt)")
    parser.add_argument("--conf", type=float, default=None, help="detection confidence threshold")
    parser.add_argument("--iou", type=float, default=None, help="NMS IoU threshold")
    parser.add_argument("--imgsz", type=int, default=None, help="network input size (default 640)")
    parser.add_argument("--device", default=None, help="e.g. cpu, cuda:0 (default: Ultralytics chooses)")
    parser.add_argument("--classes", default=None, help="comma-separated COCO class names to keep (default all)")
    parser.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                        help="MCAP chunk compression (default lz4: fast; zstd: smaller)")
    parser.add_argument("--force", action="store_true", help="overwrite OUT.mcap")


def config_from_args(args: argparse.Namespace):
    from scenevggt.semantics.config import SemanticsConfig

    cfg = SemanticsConfig(segmenter=args.segmenter)
    if args.weights is not None:
        cfg.yolo_weights = args.weights
    if args.conf is not None:
        cfg.yolo_conf = args.conf
    if args.iou is not None:
        cfg.yolo_iou = args.iou
    if args.imgsz is not None:
        cfg.yolo_imgsz = args.imgsz
    cfg.yolo_device = args.device
    if args.classes:
        cfg.classes = [c.strip() for c in args.classes.split(",") if c.strip()]
    return cfg.validate()


def make_segmenter(config):
    """The segmenter to run (tests replace this to run without Ultralytics)."""
    from scenevggt.semantics.segmenter import build_segmenter

    return build_segmenter(config)


def run(args: argparse.Namespace) -> int:
    from scenevggt.replay.segment_recording import segment_recording

    import os

    from data_schemas.atomic import same_file
    from data_schemas.reader import McapFile
    from scenevggt.errors import OutputError, ScenevggtError

    config = config_from_args(args)
    if same_file(args.input, args.output):  # also through a symlink or a hard link
        raise OutputError(f"{args.output}: is the input {args.input}; write the output to another path")
    McapFile(args.input)  # a missing or broken input fails before a model is loaded
    if os.path.exists(args.output) and not args.force:
        raise OutputError(f"{args.output}: exists (use --force to overwrite)")
    segmenter = make_segmenter(config)
    try:
        report = segment_recording(args.input, args.output, segmenter, config, force=args.force,
                                   compression=args.compression)
    except ScenevggtError as exc:  # a segmenter's complaint about a frame: say which file it is about
        if str(args.input) in str(exc) or str(args.output) in str(exc):
            raise
        raise type(exc)(f"{args.input}: {exc}") from None
    print(report.text(), file=sys.stdout)
    return 0
