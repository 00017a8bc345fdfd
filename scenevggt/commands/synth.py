"""`scenevggt synth -o OUT.mcap`: render the built-in synthetic assistive scene (or `--format tum OUTDIR`)."""

from __future__ import annotations

import argparse

HELP = "render the built-in synthetic assistive scene (chairs, people, bags, a scripted change) to MCAP or TUM"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("output", nargs="?", metavar="OUT", help="output .mcap file (or folder with --format tum)")
    parser.add_argument("-o", "--output", dest="output_opt", metavar="OUT", help="output .mcap file / TUM folder")
    parser.add_argument("--format", choices=["mcap", "tum"], default="mcap",
                        help="mcap (default) or a TUM RGB-D folder (rgb/, depth/, *.txt)")
    parser.add_argument("--seed", type=int, default=0, help="textures and hand tremor (default 0)")
    parser.add_argument("--frames", type=int, default=None,
                        help="frames at 30 Hz (default 300 = 10 s, the whole story; the script scales with it)")
    parser.add_argument("--width", type=int, default=640, help="colour width (default 640)")
    parser.add_argument("--height", type=int, default=480, help="colour height (default 480)")
    parser.add_argument("--phone-depth", action="store_true",
                        help="phone-LiDAR-like depth: 256x192 with its own calibration, noise, holes, confidence")
    parser.add_argument("--depth-noise", type=float, default=None, metavar="S",
                        help="relative depth noise sigma (z * S); default 0, or 0.01 with --phone-depth")
    parser.add_argument("--image-noise", type=float, default=0.0, metavar="S",
                        help="Gaussian colour noise sigma in grey levels (default 0)")
    parser.add_argument("--sensor", choices=["kinect", "ideal"], default="kinect",
                        help="kinect (default): a hand-held Kinect-like sensor (depth noise ~z^2, disparity steps, "
                             "holes, depth 2-16 ms after colour, 4%% colour frames without depth, rolling shutter, "
                             "motion blur, auto-exposure, hand jitter and a 183 deg/s glance); ideal: perfect "
                             "simultaneous colour and depth on the smooth path (the scene before the sensor model)")
    parser.add_argument("--masks", choices=["noisy", "exact"], default="noisy",
                        help="noisy (default): instance masks as a real segmenter gives them (misses, flicker, "
                             "eroded/dilated edges, chair<->couch and backpack<->handbag confusion, false "
                             "positives, scores); exact: the ground-truth masks")
    parser.add_argument("--drop-unpaired", action="store_true",
                        help="leave out colour frames that have no depth (as `convert tum --drop-unpaired`)")
    parser.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                        help="MCAP chunk compression (default lz4)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")


def run(args: argparse.Namespace) -> int:
    from converters.synthetic import SynthConfig, generate_synthetic_mcap, generate_synthetic_tum
    from converters.synthetic.config import DEFAULT_FRAMES, SynthConfigError

    if args.output and args.output_opt and args.output != args.output_opt:
        raise SynthConfigError(f"two outputs given ({args.output!r} and -o {args.output_opt!r}): give one")
    output = args.output_opt or args.output
    if not output:
        raise SynthConfigError("no output given: scenevggt synth -o OUT.mcap (or --format tum OUTDIR)")
    config = SynthConfig(seed=args.seed, frames=DEFAULT_FRAMES if args.frames is None else args.frames,
                         width=args.width, height=args.height, phone_depth=args.phone_depth,
                         depth_noise=args.depth_noise, image_noise=args.image_noise, sensor=args.sensor,
                         masks=args.masks, drop_unpaired=args.drop_unpaired)
    if args.format == "tum":
        report = generate_synthetic_tum(output, config, force=args.force)
    else:
        report = generate_synthetic_mcap(output, config, force=args.force, compression=args.compression)
    print(report.text())
    return 0
