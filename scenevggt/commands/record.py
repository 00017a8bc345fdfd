"""`scenevggt record SOURCE -o SESSION.mcap`: capture a camera, stream, RGB-D device or video file to MCAP.

While recording the data goes to SESSION.mcap.partial, flushed at least every second; a clean finish
(end of stream, --duration, Ctrl-C, SIGTERM, a failing source) renames it to SESSION.mcap. After a
crash, `scenevggt recover SESSION.mcap.partial -o SESSION.mcap` rescues every flushed second.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "record a camera / stream / RealSense / video file to a crash-safe MCAP session"


def add_source_arguments(parser: argparse.ArgumentParser, source_required: bool = True) -> None:
    """Options shared by `record` and `live`."""
    parser.add_argument("source", metavar="SOURCE", nargs=None if source_required else "?",
                        help="camera index (0), device path (/dev/video0), stream URL (rtsp://...), video file, "
                             "'realsense[:SERIAL]' (needs pyrealsense2), or 'synthetic[:WxH]'")
    parser.add_argument("--calibration", metavar="FILE", type=Path,
                        help="OpenCV FileStorage or ROS camera_info YAML; default: the device's own intrinsics, "
                             "else a pinhole guess (fx=fy=width) marked as guessed in the metadata")
    parser.add_argument("--fps", type=float, help="camera: requested frame rate; video file / synthetic: replay "
                                                   "it in real time at this rate (default: as fast as written)")
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S seconds of capture time")
    parser.add_argument("--width", type=int, help="requested capture width (cameras)")
    parser.add_argument("--height", type=int, help="requested capture height (cameras)")
    parser.add_argument("--start-time", type=float, default=0.0, metavar="UNIX_S",
                        help="video files: Unix time of the first frame; stamps are this plus the file's frame "
                             "times, so recording a file is deterministic (default 0)")
    codec = parser.add_mutually_exclusive_group()
    codec.add_argument("--jpeg-quality", type=int, default=90, metavar="Q", help="colour as JPEG (default, Q=90)")
    codec.add_argument("--png", action="store_true", help="colour as lossless PNG")
    parser.add_argument("--note", default="", help="operator note stored in the metadata")
    parser.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                        help="MCAP chunk compression (default lz4: cheap enough for live capture)")
    parser.add_argument("--queue", type=int, default=64, metavar="FRAMES",
                        help="frames buffered between capture and writer before frames are dropped (default 64)")
    parser.add_argument("--quiet", action="store_true", help="no status line")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_source_arguments(parser)
    parser.add_argument("-o", "--output", required=True, type=Path, help="session .mcap to write")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output (and its .partial)")


def check_numbers(args: argparse.Namespace) -> None:
    """Refuse numbers no capture can use (NaN, negative, zero where a count is needed) before opening anything."""
    import math

    from scenevggt.errors import ConfigError

    if args.jpeg_quality is not None and not 1 <= args.jpeg_quality <= 100:
        raise ConfigError(f"--jpeg-quality must be 1..100, got {args.jpeg_quality}")
    if args.queue < 1:
        raise ConfigError(f"--queue must be >= 1 frame, got {args.queue}")
    for flag, value in (("--fps", args.fps), ("--duration", args.duration)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{flag} must be a finite number > 0, got {value}")
    for flag, value in (("--width", args.width), ("--height", args.height)):
        if value is not None and value < 1:
            raise ConfigError(f"{flag} must be >= 1 pixel, got {value}")
    if not (math.isfinite(args.start_time) and args.start_time >= 0):
        raise ConfigError(f"--start-time must be a finite number of seconds >= 0, got {args.start_time}")


def record_options(args: argparse.Namespace, output: Path, force: bool):
    from recorders.calibration import load_calibration_file
    from recorders.encoding import ColorCodec
    from recorders.recorder import RecordOptions

    check_numbers(args)
    calib = load_calibration_file(args.calibration) if args.calibration else None  # fail before any capture
    codec = ColorCodec("png") if args.png else ColorCodec("jpeg", args.jpeg_quality)
    return RecordOptions(output=output, codec=codec, calibration_file=calib, duration_s=args.duration,
                         note=args.note, force=force, compression=args.compression, queue_frames=args.queue,
                         start_time_ns=int(round(args.start_time * 1e9)), status=not args.quiet)


def check_output(output: Path, force: bool) -> None:
    from data_schemas.errors import OutputError
    from recorders.session import partial_path_for

    if output.exists() and not force:
        raise OutputError(f"{output}: output already exists (use --force to overwrite)")
    partial = partial_path_for(output)
    if partial.exists() and not force:
        raise OutputError(f"{partial}: an earlier recording to {output} did not finish; rescue it with "
                          f"`scenevggt recover {partial} -o {output}`, or use --force to discard it")


def open_source_from_args(args: argparse.Namespace):
    from recorders.source import open_source

    return open_source(args.source, fps=args.fps, start_time_ns=int(round(args.start_time * 1e9)),
                       width=args.width, height=args.height)


def run(args: argparse.Namespace) -> int:
    from recorders.recorder import record

    options = record_options(args, args.output, args.force)
    check_output(args.output, args.force)
    source = open_source_from_args(args)
    try:
        report = record(source, options)
    except KeyboardInterrupt:
        from recorders.session import partial_path_for

        partial = partial_path_for(args.output)
        if partial.exists():
            print(f"scenevggt record: stopped without finishing; rescue the data with "
                  f"`scenevggt recover {partial} -o {args.output}`", file=sys.stderr)
        raise
    print(report.text(), file=sys.stderr)
    if report.failure:
        print(f"scenevggt record: source failed mid-stream, recording ended cleanly: {report.failure}",
              file=sys.stderr)
    return 0
