"""`scenevggt live SOURCE -o OUT.mcap [--record SESSION.mcap]`: the pipeline on a stream as it arrives.

Skip policy (keep-newest): when the pipeline is still busy with a frame and another one is already
waiting, the waiting one is skipped for the newest; skipped frames are still recorded, and their times go
into SESSION.mcap's `live` metadata. `scenevggt live --reproduce SESSION.mcap -o OUT2.mcap` (same pipeline
options) replays the session minus those frames and reproduces OUT.mcap. A video file read without
--fps is not real time: nothing is skipped, capture waits for the pipeline.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scenevggt.commands.record import add_source_arguments

HELP = "run the pipeline live on a camera / stream / video (recording the input), or reproduce such a run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from scenevggt.replay.config_args import add_config_arguments

    parser.description = __doc__.split("\n\n", 1)[1]
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    add_source_arguments(parser, source_required=False)
    parser.add_argument("-o", "--output", required=True, type=Path, help="pipeline output .mcap")
    parser.add_argument("--record", type=Path, metavar="SESSION.mcap",
                        help="also record the raw input (crash-safe, as `scenevggt record`) with the skip list")
    parser.add_argument("--reproduce", type=Path, metavar="SESSION.mcap",
                        help="instead of capturing: replay a session recorded by `live --record`, skipping the "
                             "frames the live run skipped")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    add_config_arguments(parser)


def _pipeline(args: argparse.Namespace):
    from scenevggt.replay.config_args import built_in_factory, config_from_args, load_factory
    from scenevggt.replay.determinism import apply_determinism

    config = config_from_args(args)
    factory = load_factory(args.pipeline) or built_in_factory()
    apply_determinism(config)
    return config, factory(config)


def output_metadata(config, pipeline, mode: str, session: Path | None) -> dict[str, str]:
    """Identical for a live run and its reproduction, apart from `mode`."""
    from recorders.live import SKIP_POLICY
    from scenevggt.replay.provenance import code_version, pipeline_name, weights_digest

    return {"format": "1", "complete": "true", "mode": mode, "config": config.to_json(),
            "code_version": code_version(), "pipeline": pipeline_name(pipeline),
            "weights_sha256": weights_digest(pipeline), "skip_policy": SKIP_POLICY,
            "session_name": session.name if session else ""}


def run(args: argparse.Namespace) -> int:
    from recorders.live import replay_with_skips, run_live
    from recorders.live_output import BlockResultFile
    from scenevggt.commands.record import check_output, open_source_from_args, record_options
    from scenevggt.errors import ConfigError, OutputError

    if (args.source is None) == (args.reproduce is None):
        raise ConfigError("give either SOURCE (live capture) or --reproduce SESSION.mcap")
    if args.record is not None and args.reproduce is not None:
        raise ConfigError("--record and --reproduce exclude each other")
    session = args.record or args.reproduce
    if session is not None and Path(session).resolve() == Path(args.output).resolve():
        raise OutputError(f"{args.output}: the pipeline output and the session must be different files")
    if args.output.exists() and not args.force:
        raise OutputError(f"{args.output}: output already exists (use --force to overwrite)")
    if args.reproduce is not None:
        from recorders.live import read_skip_list

        skips = read_skip_list(args.reproduce)  # a clear error before the pipeline is built
        config, pipeline = _pipeline(args)
        with BlockResultFile(args.output, output_metadata(config, pipeline, "reproduce", args.reproduce),
                             force=args.force, final_poses=getattr(pipeline, "final_trajectory", None)) as out:
            fed = replay_with_skips(args.reproduce, pipeline, out.write, skips)
        print(f"live --reproduce: fed {fed} frames ({len(skips)} skipped as recorded), {out.results} block results "
              f"-> {args.output}", file=sys.stderr)
        return 0
    options = record_options(args, args.record or Path("unused.mcap"), args.force)
    if args.record is not None:
        check_output(args.record, args.force)
    config, pipeline = _pipeline(args)
    source = open_source_from_args(args)
    with BlockResultFile(args.output, output_metadata(config, pipeline, "live", args.record),
                         force=args.force, final_poses=getattr(pipeline, "final_trajectory", None)) as out:
        report = run_live(source, pipeline, out.write, record=options if args.record else None,
                          codec=options.codec, calibration_file=options.calibration_file,
                          duration_s=options.duration_s, status=options.status)
    print(report.text(), file=sys.stderr)
    if report.failure:
        print(f"scenevggt live: source failed mid-stream, run ended cleanly: {report.failure}", file=sys.stderr)
    return 0
