"""Which effect of the synthetic sensor model costs the rgbd backend how much: one effect off at a time.

Renders the realistic scene (`--sensor kinect --masks noisy`, colour frames without depth kept, as in the
demo), then the same scene with one effect switched off (its module constants patched for the
run), replays each through the pipeline (rgbd backend, recorded masks) and prints one table, measured
in the same run: ATE SE3 and Sim3 with the scale, objects found, false change events, seat accuracy.

    python benchmarks/synth_realism.py                          # 300 frames at 320x240, all rows
    python benchmarks/synth_realism.py --width 160 --height 120 --only all,ideal,no-auto-exposure
    python benchmarks/synth_realism.py --seeds 0,1 --keep /tmp/realism   # ATE per seed; keep the scenes
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

from converters.progress import set_progress
from converters.synthetic import colour_camera, kinect_depth, path, sensor_timing

# row name -> (SynthConfig overrides, {module: {constant: value}})
ROWS: dict[str, tuple[dict, dict]] = {
    "all": ({}, {}),
    "exact-masks": ({"masks": "exact"}, {}),
    "no-auto-exposure": ({}, {colour_camera: {"GAIN_RANGE": (1.0, 1.0)}}),
    "no-rolling-shutter": ({}, {colour_camera: {"READOUT_S": 0.0}}),
    "no-motion-blur": ({}, {colour_camera: {"MIN_BLUR_PX": 1e9}}),
    "no-depth-offset": ({}, {sensor_timing: {"DEPTH_OFFSET_MS": (0.0, 0.0), "OFFSET_JITTER_MS": 0.0}}),
    "no-depth-noise": ({}, {kinect_depth: {"DISPARITY_NOISE_PX": 0.0, "DISPARITY_STEP_PX": 1e-6}}),
    "no-fast-glance": ({}, {path: {"GLANCE_DEG": 0.0}}),
    "no-jitter": ({}, {path: {"JITTER_ROT_DEG": 0.0, "JITTER_TRANS_M": 0.0}}),
    "no-colour-only": ({}, {sensor_timing: {"COLOUR_ONLY_RATE": 0.0}}),
    "ideal": ({"sensor": "ideal", "masks": "exact"}, {}),
}


@contextlib.contextmanager
def patched(changes: dict):
    old = {(m, k): getattr(m, k) for m, kv in changes.items() for k in kv}
    try:
        for m, kv in changes.items():
            for k, v in kv.items():
                setattr(m, k, v)
        yield
    finally:
        for (m, k), v in old.items():
            setattr(m, k, v)


def run_row(name: str, seed: int, args, work: Path) -> dict:
    from converters.synthetic import SynthConfig, generate_synthetic_mcap
    from scenevggt.config import PipelineConfig
    from scenevggt.eval.evaluate import EvalOptions, evaluate
    from scenevggt.replay import ReplayOptions, replay
    from scenevggt.semantics.config import SemanticsConfig

    overrides, changes = ROWS[name]
    kind = {"sensor": "kinect", "masks": "noisy", **overrides}
    config = SynthConfig(seed=seed, frames=args.frames, width=args.width, height=args.height,
                         **kind)
    scene, out = work / f"{name}.s{seed}.input.mcap", work / f"{name}.s{seed}.mcap"
    with patched(changes):
        generate_synthetic_mcap(scene, config, force=True)
    t0 = time.perf_counter()
    replay(scene, out, PipelineConfig(semantics=SemanticsConfig(segmenter="recorded"), threads=args.threads),
           ReplayOptions(force=True, progress=False))
    wall = time.perf_counter() - t0
    sim3, _, _ = evaluate(out, scene)
    se3, _, _ = evaluate(out, scene, EvalOptions(alignment="se3"))
    return {"row": name, "seed": seed, "ate_se3_m": se3["ate_rmse"], "ate_sim3_m": sim3["ate_rmse"], "scale": sim3["scale"],
            "objects": sim3.get("objects", {}), "replay_s": wall}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--seeds", default="0", help="comma-separated scene seeds; each row runs on every seed")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--only", help=f"comma-separated rows (default all: {', '.join(ROWS)})")
    ap.add_argument("--keep", type=Path, help="keep the rendered scenes and replays in this folder")
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" / "synth_realism.json")
    args = ap.parse_args()
    names = args.only.split(",") if args.only else list(ROWS)
    seeds = [int(s) for s in args.seeds.split(",")]
    unknown = [n for n in names if n not in ROWS]
    if unknown:
        ap.error(f"unknown rows {unknown}; known: {', '.join(ROWS)}")
    set_progress(False)  # one line per row instead of per-frame bars
    rows = []
    print(f"{args.frames} frames {args.width}x{args.height}, seeds {seeds}, rgbd backend, recorded masks")
    print(f"{'row':>20} {'seed':>4} {'ATE se3 m':>10} {'ATE sim3 m':>10} {'scale':>7} {'objects':>8} {'ID sw':>6} "
          f"{'events':>7} {'false ev':>8} {'seats':>6}", flush=True)
    with contextlib.ExitStack() as stack:
        work = args.keep if args.keep else Path(stack.enter_context(tempfile.TemporaryDirectory()))
        work.mkdir(parents=True, exist_ok=True)
        for name, seed in ((n, s) for n in names for s in seeds):  # each row as soon as it is measured
            r = run_row(name, seed, args, work)
            rows.append(r)
            o = r["objects"]
            seats = "-" if o.get("seat_accuracy") is None else f"{o['seat_accuracy']:.3f}"
            print(f"{r['row']:>20} {seed:>4} {r['ate_se3_m']:10.4f} {r['ate_sim3_m']:10.4f} {r['scale']:7.3f} "
                  f"{o.get('found', '-')!s:>4}/{o.get('gt_objects', '-')!s:<3} {o.get('id_switches', '-')!s:>6} "
                  f"{o.get('events_detected', '-')!s:>7} {o.get('events_false', '-')!s:>8} {seats:>6}", flush=True)
    if len(seeds) > 1:  # the mean over seeds, one line per row
        print(f"{'mean over seeds':>25} {'ATE se3 m':>10} {'ATE sim3 m':>10} {'scale':>7}")
        for name in names:
            rs = [r for r in rows if r["row"] == name]
            print(f"{name:>25} {sum(r['ate_se3_m'] for r in rs) / len(rs):10.4f} "
                  f"{sum(r['ate_sim3_m'] for r in rs) / len(rs):10.4f} {sum(r['scale'] for r in rs) / len(rs):7.3f}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"config": vars(args) | {"json": str(args.json)}, "rows": rows}, indent=1,
                                    sort_keys=True, default=str) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
