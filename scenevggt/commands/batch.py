"""`scenevggt batch replay INPUTS... -o OUTDIR`: replay many recordings in parallel, score and summarise them."""

from __future__ import annotations

import argparse
import sys

from scenevggt.replay.config_args import SHORTCUTS, add_config_arguments

HELP = "replay many recordings in parallel (a process pool or a Ray cluster), evaluate them, print one table"

EPILOG = """\
INPUTS: recording files, folders (every .mcap inside) or manifests (.toml / .json: path, name, set, ground_truth
per input; see scenevggt/batch/inputs.py). Each input gives OUTDIR/<name>.mcap, the same file `scenevggt replay`
writes for it alone (diagnostics aside), and OUTDIR/<name>.eval.json where there is ground truth (the input's own
/groundtruth channels, or the manifest's ground_truth). OUTDIR/summary.json holds every row and the means.
engines: local (default) runs one task per core in worker processes, each pinned to its share of the threads;
ray runs Ray tasks on the cluster at --address (or a local Ray instance): vggt tasks ask for --gpus-per-task GPUs.
A bad input gives one failed row and the batch goes on; a task whose worker dies is re-run (--retries).
exit status: 0 when every input passed, 1 when some failed, 2 for bad arguments, 130 on Ctrl-C
(rerun with --resume to skip the outputs already complete).
"""


def _add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    from scenevggt.replay.options import OUTPUT_NAMES

    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("inputs", nargs="+", metavar="INPUT", help="recording, folder of recordings, or manifest")
    parser.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output folder (created)")
    g = parser.add_argument_group("batch")
    g.add_argument("--engine", choices=["local", "ray"], default="local", help="local process pool (default) or Ray")
    g.add_argument("--address", help="Ray cluster address (auto, ray://HEAD:10001); default: a local Ray instance")
    g.add_argument("--max-parallel", type=int, metavar="N",
                   help="at most N tasks at once (default: one per core; ray: what the cluster fits)")
    g.add_argument("--gpus-per-task", type=float, default=1.0, metavar="G",
                   help="GPUs a vggt task asks Ray for (default 1; rgbd tasks ask for none)")
    g.add_argument("--cpus-per-task", type=float, default=1.0, metavar="C",
                   help="CPUs a task asks Ray for, also its thread count (default 1)")
    g.add_argument("--retries", type=int, default=2, help="re-runs of a task whose worker died (default 2)")
    g.add_argument("--resume", action="store_true", help="skip inputs whose output (and evaluation) are complete")
    g.add_argument("--force", action="store_true", help="overwrite existing outputs")
    g.add_argument("--no-eval", action="store_true", help="do not evaluate against ground truth")
    g.add_argument("--align", choices=["sim3", "se3", "none"], default="sim3",
                   help="alignment for the evaluation (default sim3, as `scenevggt eval`)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar (the per-input lines stay)")
    r = parser.add_argument_group("replay options (as `scenevggt replay`)")
    r.add_argument("--start", help="first frame time")
    r.add_argument("--end", help="end time, exclusive")
    r.add_argument("--every", type=int, default=1, help="feed every N-th colour frame")
    r.add_argument("--no-depth", action="store_true", help="do not feed recorded depth to the pipeline")
    r.add_argument("--no-instances", action="store_true", help="do not feed recorded instance masks")
    r.add_argument("--no-output", action="append", default=[], choices=sorted(OUTPUT_NAMES),
                   help="leave an output channel out (repeatable)")
    r.add_argument("--with-input", action="store_true", help="copy colour images + calibration into each output")
    r.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                   help="chunk compression of each output (default lz4)")
    add_config_arguments(parser)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="batch_command", metavar="ACTION", required=True)
    _add_replay_arguments(sub.add_parser("replay", help="replay every input into OUTDIR",
                                         description="replay every input into OUTDIR, evaluate, summarise"))


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from scenevggt.batch.engine import EngineSpec
    from scenevggt.batch.inputs import expand_inputs
    from scenevggt.batch.run import plan_tasks, print_summary, run_batch
    from scenevggt.config import load_config
    from scenevggt.errors import OutputError
    from scenevggt.eval.evaluate import EvalOptions
    from scenevggt.replay import ReplayOptions, parse_time_bound
    from scenevggt.replay.config_args import load_factory
    from scenevggt.replay.options import output_topics

    spec = EngineSpec(args.engine, args.address, args.max_parallel, args.cpus_per_task, args.gpus_per_task,
                      args.retries)
    spec.validate()
    options = ReplayOptions(
        start=parse_time_bound(args.start) if args.start else None,
        end=parse_time_bound(args.end) if args.end else None, every=args.every, load_depth=not args.no_depth,
        load_instances=not args.no_instances, outputs=output_topics(args.no_output), with_input=args.with_input,
        force=args.force, compression=args.compression, progress=False)
    options.validate()
    overrides = {key: getattr(args, dest, None) for dest, key in SHORTCUTS.items()}

    def make_config(sets: tuple[str, ...]):
        return load_config(args.config, sets=[*args.set, *sets], overrides=overrides)

    items = expand_inputs(args.inputs)
    for item in items:
        make_config(item.sets)  # a bad override is an argument error before anything runs
    load_factory(args.pipeline)  # same for a bad --pipeline
    outdir = Path(args.output)
    if outdir.exists() and not outdir.is_dir():
        raise OutputError(f"{outdir}: exists and is not a folder")
    outdir.mkdir(parents=True, exist_ok=True)
    plan = plan_tasks(items, outdir, make_config, options, pipeline=args.pipeline, evaluate=not args.no_eval,
                      eval_options=EvalOptions(alignment=args.align), resume=args.resume)
    try:
        results = run_batch(plan, outdir, spec, vggt_gpus=args.gpus_per_task,
                            progress_bar=False if args.no_progress else None)
    except KeyboardInterrupt:
        print(f"batch interrupted; {outdir / 'summary.json'} lists what finished; rerun with --resume",
              file=sys.stderr)
        return 130
    print(print_summary(results))
    failed = sum(not r.ok for r in results)
    print(f"{len(results)} inputs: {len(results) - failed} ok, {failed} failed -> {outdir}")
    return 1 if failed else 0
