"""`scenevggt demo`: the whole system end to end on the built-in synthetic scene, no GPU, no downloads.

Renders the scene (next to OUT, or in a temporary folder) with the realistic defaults (a hand-held
Kinect-like sensor and noisy instance masks; `--sensor ideal --masks exact` for the perfect scene),
replays it through the pipeline (rgbd backend + recorded masks by default), writes the output MCAP and prints the evaluation against the
scene's ground truth (trajectory, objects, change events, free seats).
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "render the synthetic scene, run the pipeline on it and print the evaluation (CPU, a minute or two)"

DEFAULT_FRAMES = 300


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", metavar="OUT.mcap",
                        help="keep the pipeline output here (and the rendered input beside it as OUT.input.mcap); "
                             "without it everything lives in a temporary folder that is removed afterwards")
    parser.add_argument("--frames", type=int, default=DEFAULT_FRAMES,
                        help=f"frames of the synthetic story at 30 Hz (default {DEFAULT_FRAMES})")
    parser.add_argument("--width", type=int, default=640, help="colour width (default 640)")
    parser.add_argument("--height", type=int, default=480, help="colour height (default 480)")
    parser.add_argument("--phone-depth", action="store_true", help="phone-LiDAR-like depth (256x192, noisy)")
    parser.add_argument("--seed", type=int, default=0, help="the scene's seed (textures, motion, sensor noise)")
    parser.add_argument("--sensor", choices=["kinect", "ideal"], default="kinect",
                        help="the scene's sensor model: kinect (default, a hand-held Kinect-like camera) or ideal "
                             "(see `scenevggt synth --help`)")
    parser.add_argument("--masks", choices=["noisy", "exact"], default="noisy",
                        help="the scene's recorded instance masks: noisy (default, as a real segmenter) or exact "
                             "(see `scenevggt synth --help`)")
    parser.add_argument("--backend", choices=["rgbd", "vggt"], default="rgbd",
                        help="geometry backend: rgbd (CPU, default) or vggt (the paper's; needs --weights, a GPU)")
    parser.add_argument("--weights", metavar="PATH", help="VGGT weights (.safetensors / .pt) for --backend vggt")
    parser.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda for vggt when present)")
    parser.add_argument("--segmenter", choices=["recorded", "none", "yolo"], default="recorded",
                        help="instance masks: recorded (the scene's ground-truth masks, default), none, or yolo")
    parser.add_argument("--threads", type=int, default=2, help="CPU threads (default 2)")
    parser.add_argument("--force", action="store_true", help="overwrite OUT and its input file")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def _device(args: argparse.Namespace) -> str:
    if args.device:
        return args.device
    if args.backend == "vggt":
        import torch

        return "cuda" if torch.cuda.is_available() else "cpu"
    return "cpu"


def run(args: argparse.Namespace) -> int:
    import shutil
    import tempfile
    import time

    from converters.synthetic import SynthConfig, generate_synthetic_mcap
    from scenevggt.commands.eval import format_report
    from scenevggt.config import PipelineConfig
    from scenevggt.errors import ConfigError, OutputError
    from scenevggt.eval.evaluate import evaluate
    from scenevggt.geometry.config import GeometryConfig
    from scenevggt.replay import ReplayOptions, replay
    from scenevggt.replay.config_args import built_in_factory
    from scenevggt.replay.determinism import apply_determinism
    from scenevggt.semantics.config import SemanticsConfig

    if args.backend == "vggt" and not args.weights:
        raise ConfigError("--backend vggt needs --weights PATH (the VGGT-1B checkpoint; the demo downloads nothing)")
    synth = SynthConfig(seed=args.seed, frames=args.frames, width=args.width, height=args.height,
                        phone_depth=args.phone_depth, sensor=args.sensor, masks=args.masks)
    config = PipelineConfig(geometry=GeometryConfig(backend=args.backend, weights=args.weights),
                            semantics=SemanticsConfig(segmenter=args.segmenter), threads=args.threads,
                            device=_device(args))
    temp = None
    if args.output:
        output = Path(args.output)
        scene = output.with_name(output.stem + ".input.mcap")
        for target in (output, scene):
            if target.exists() and not args.force:
                raise OutputError(f"{target} exists (use --force to overwrite)")
        parent = output.parent if str(output.parent) else Path(".")
        if not parent.is_dir():  # the same rule as replay, convert and synth: outputs go into existing folders
            raise OutputError(f"{output}: output folder {parent} does not exist")
    else:
        temp = Path(tempfile.mkdtemp(prefix="scenevggt-demo-"))
        output, scene = temp / "demo.mcap", temp / "demo.input.mcap"
    from converters.progress import progress_enabled, set_progress

    # the converters' bars (the rendering) have no flag of their own: switched off here, restored at the end
    progress_before = set_progress(progress_enabled() and not args.no_progress)
    rendered = False
    try:
        # every option is checked before the long work: building the pipeline loads the backend, its weights
        # and the segmenter (e.g. yolo without ultralytics fails here, in a second, not after the rendering)
        apply_determinism(config)
        pipeline = built_in_factory()(config)
        t0 = time.perf_counter()
        generate_synthetic_mcap(scene, synth, force=True)
        rendered = True
        t1 = time.perf_counter()
        summary = replay(scene, output, config, ReplayOptions(force=True, progress=not args.no_progress),
                         pipeline=pipeline)
        rendered = False  # the run succeeded: keep the input beside the output
        t2 = time.perf_counter()
        report, _, _ = evaluate(output, scene)
        print(f"synthetic scene: {args.frames} frames {args.width}x{args.height}, seed {args.seed}, sensor {args.sensor}, "
              f"masks {args.masks} in {t1 - t0:.1f} s"
              + (f" -> {scene}" if temp is None else ""))
        print(f"pipeline ({args.backend} backend, {args.segmenter} segmenter): {summary.frames_processed} frames, "
              f"{summary.blocks} blocks in {t2 - t1:.1f} s ({summary.fps:.1f} frames/s)"
              + (f" -> {output}" if temp is None else ""))
        print(format_report(report))
        if args.backend == "rgbd":
            raw_ate, raw_rpe = _se3_errors(output, scene, "raw")
            print(f"ATE (se3, no scale; sensor depth is metric): RMSE {raw_ate:.6f} m")
            smooth_ate, smooth_rpe = _se3_errors(output, scene, "smoothed")
            print(f"ATE of the CCMA-smoothed poses (se3): RMSE {smooth_ate:.6f} m, "
                  f"RPE {smooth_rpe * 1000:.1f} mm/frame (raw {raw_rpe * 1000:.1f})")
            final_ate, _ = _se3_errors(output, scene, "final")
            print(f"ATE of the final trajectory (se3; the raw poses after the pose graph's later loop closures): "
                  f"RMSE {final_ate:.6f} m")
        if args.segmenter != "none":
            from scenevggt.eval.seat_answers_file import answer_at, format_answer

            print("what the user hears at the end of the walk:")
            print(format_answer(answer_at(output)))
    finally:
        set_progress(progress_before)
        if temp is not None:
            shutil.rmtree(temp, ignore_errors=True)
        elif rendered:  # a failed run leaves no rendered input behind to block the rerun
            scene.unlink(missing_ok=True)
    return 0


def _se3_errors(output: Path, scene: Path, pose: str) -> tuple[float, float]:
    """ATE and RPE (metres, RMSE) of a pose channel without scale; raw: the backend's poses, which the map is built
    with; smoothed: what the paper's CCMA step makes of them; final: the raw poses as the pose graph's last state has
    them. The trajectory alone: the objects were scored above."""
    from scenevggt.eval.ate import compute_ate, compute_rpe
    from scenevggt.eval.trajectory_io import load_trajectory

    ate = compute_ate(load_trajectory(scene, "gt"), load_trajectory(output, pose), "se3")
    rpe = compute_rpe(ate.reference, ate.estimate, 1)
    return float(ate.stats["rmse"]), float(rpe.stats["rmse"])
