"""`scenevggt replay IN.mcap -o OUT.mcap`: run the pipeline over a recording, deterministically."""

from __future__ import annotations

import argparse
import sys

from scenevggt.replay.config_args import add_config_arguments, config_from_args, load_factory

HELP = "replay a recording through the pipeline into an output MCAP (deterministic; poses, map, objects)"

EPILOG = """\
time bounds: seconds from the first colour frame (2.5, 2.5s, 2500000000ns), or absolute log time with a
leading @ (@1305031102.5, @1305031102500000000ns); the range is [start, end).
determinism: the same input, config and weights give the same output apart from the diagnostics channel;
the output's "replay" metadata holds the effective config, code version, input and weights digests.
Ctrl-C: the current frame finishes, then what is done is written as OUT.incomplete.mcap
(complete=false); nothing is written at OUT. A second Ctrl-C stops at once.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from scenevggt.replay.options import OUTPUT_NAMES

    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("input", help="input recording (.mcap with colour + calibration)")
    parser.add_argument("-o", "--output", required=True, help="output .mcap")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")
    parser.add_argument("--rate", type=float, default=0.0,
                        help="1 = recorded timing, R = R times real time, 0 = as fast as possible (default)")
    parser.add_argument("--start", help="first frame time (see below)")
    parser.add_argument("--end", help="end time, exclusive (see below)")
    parser.add_argument("--every", type=int, default=1, help="feed every N-th colour frame (default 1: all)")
    parser.add_argument("--no-depth", action="store_true", help="do not feed recorded depth to the pipeline")
    parser.add_argument("--no-instances", action="store_true",
                        help="do not feed recorded instance masks to the pipeline")
    parser.add_argument("--no-output", action="append", default=[], choices=sorted(OUTPUT_NAMES),
                        help="leave an output channel out (repeatable)")
    parser.add_argument("--with-input", action="store_true",
                        help="copy the colour images + calibration into the output (Foxglove shows them)")
    parser.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                        help="MCAP chunk compression (default lz4: fast; zstd: smaller)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_arguments(parser)


def semantics_off_notice(input_path: str, load_instances: bool) -> str | None:
    """One line at the start: without a segmenter there are no objects, change events or seat answers.
    None when the input cannot be read: the replay then reports that, as its only line."""
    from data_schemas import topics as T
    from data_schemas.reader import McapFile
    from scenevggt.errors import ScenevggtError

    try:
        has_masks = T.INSTANCE_IMAGE in McapFile(input_path).topics()
    except (ScenevggtError, OSError):
        return None
    hint = ("the input has recorded instance masks: add --segmenter recorded to use them" if has_masks and
            load_instances else "the input has no instance masks: use --segmenter yolo, or `scenevggt segment` first")
    return f"replay: notice: segmenter none, so no objects, change events or seat answers ({hint})"


def run(args: argparse.Namespace) -> int:
    from scenevggt.replay import ReplayOptions, parse_time_bound, replay
    from scenevggt.replay.options import output_topics

    config = config_from_args(args)
    options = ReplayOptions(
        rate=args.rate, start=parse_time_bound(args.start) if args.start else None,
        end=parse_time_bound(args.end) if args.end else None, every=args.every, load_depth=not args.no_depth,
        load_instances=not args.no_instances, outputs=output_topics(args.no_output), with_input=args.with_input,
        force=args.force, compression=args.compression, progress=not args.no_progress)
    factory = load_factory(args.pipeline)
    if factory is None and config.semantics.segmenter == "none":
        from pathlib import Path

        from scenevggt.replay.runner import check_target

        check_target(Path(args.output), Path(args.input), options.force)  # a bad -o stays the only line
        notice = semantics_off_notice(args.input, options.load_instances)
        if notice:
            print(notice, file=sys.stderr, flush=True)
    summary = replay(args.input, args.output, config, options, pipeline_factory=factory)
    if not summary.complete:
        print(f"replay interrupted after {summary.frames_processed}/{summary.frames_total} frames; partial output "
              f"(complete=false) kept as {summary.output}; nothing written at {args.output}", file=sys.stderr)
        return 130
    line = (f"replay: {summary.frames_processed} frames, {summary.blocks} blocks, {summary.messages} messages in "
            f"{summary.wall_s:.1f} s ({summary.fps:.1f} frames/s) -> {summary.output}")
    if summary.lateness_ns:
        import numpy as np

        late = np.abs(np.array(summary.lateness_ns, dtype=np.float64)) / 1e6
        line += f"; pacing |late| median {np.median(late):.2f} ms, p99 {np.percentile(late, 99):.2f} ms"
    print(line)
    return 0
