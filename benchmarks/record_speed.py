"""Recorder speed: CPU used to record 640x480 colour (+ depth) at 30 fps, drops, and the margin.

For each configuration: record a paced source at 30 fps for a few seconds and measure the process's CPU
time (all threads: capture, encoding, MCAP writing) per wall second, i.e. cores used; then raise the
rate step by step (x1.5) until frames drop, to find the highest rate sustained without drops; and
finally record unpaced (capture waits for the writer) for the raw throughput. `cpu ms/frame` is the
least load-sensitive number (1-core fps = 1000 / it); wall-clock rates depend on what else the machine
runs (the load average is printed with the table).

Frames are real 640x480 TUM RGB-D images (colour + depth, from the shared fixtures) cycled, so JPEG/PNG
costs are realistic and generating frames costs nothing; without the fixtures a rendered pattern is used.

    python benchmarks/record_speed.py [--seconds 4] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]

from recorders.encoding import ColorCodec
from recorders.recorder import RecordOptions, record
from recorders.synthetic_source import SyntheticSource, render_pattern

SHARED = Path(os.environ.get("SCENEVGGT_SHARED", REPO.parent / "shared"))
TUM = SHARED / "fixtures" / "tum_fr1_xyz_frames"


def load_frames() -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    rgb_files = sorted((TUM / "rgb").glob("*.png"))
    depth_files = sorted((TUM / "depth").glob("*.png"))
    if rgb_files and depth_files:
        depths = [(cv2.imread(str(p), cv2.IMREAD_UNCHANGED).astype(np.float64) / 5.0).round().astype(np.uint16)
                  for p in depth_files]  # TUM stores 5000 per metre; the recorder gets millimetres like a device
        frames = [(cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB), depths[i % len(depths)])
                  for i, p in enumerate(rgb_files)]
        return frames, f"TUM fr1/xyz ({len(rgb_files)} colour, {len(depth_files)} depth images, cycled)"
    return [render_pattern(640, 480, k) for k in range(8)], "rendered pattern (fixtures not found)"


def run_once(out_dir: Path, frames, *, fps: float | None, seconds: float, depth: bool, codec: ColorCodec,
             count: int | None = None) -> dict:
    n = count if count is not None else int(round(fps * seconds))
    images = [(rgb, d if depth else None) for rgb, d in frames]
    src = SyntheticSource(images=images, fps=fps, frames=n, depth=depth)
    out = out_dir / f"bench_{time.monotonic_ns()}.mcap"
    cpu0, wall0 = time.process_time(), time.perf_counter()
    report = record(src, RecordOptions(output=out, codec=codec, status=False))
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    size = out.stat().st_size
    out.unlink()
    return {"fps_requested": fps, "frames": report.frames, "dropped": report.dropped, "wall_s": wall, "cpu_s": cpu,
            "cores": cpu / wall if wall > 0 else 0.0,
            "cpu_ms_per_frame": 1000.0 * cpu / report.frames if report.frames else 0.0, "achieved_fps": report.frames / wall if wall > 0 else 0.0,
            "mb_per_s": size / 1e6 / wall if wall > 0 else 0.0}


def margin(out_dir: Path, frames, *, depth: bool, codec: ColorCodec, seconds: float, start: float = 30.0,
           factor: float = 1.5, limit: float = 2000.0) -> tuple[float, list[dict]]:
    """Highest paced rate with zero drops (the step above it dropped, or hit `limit`)."""
    best, steps, fps = 0.0, [], start
    while fps <= limit:
        r = run_once(out_dir, frames, fps=fps, seconds=seconds, depth=depth, codec=codec)
        steps.append(r)
        if r["dropped"]:
            break
        best = fps
        fps = round(fps * factor, 1)
    return best, steps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="length of the 30 fps run per configuration")
    parser.add_argument("--step-seconds", type=float, default=3.0, help="length of each margin step")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    frames, origin = load_frames()
    configs = [("colour jpeg q90", False, ColorCodec("jpeg", 90)),
               ("colour jpeg q90 + depth 16UC1", True, ColorCodec("jpeg", 90)),
               ("colour png + depth 16UC1", True, ColorCodec("png"))]
    results = {"frames": origin, "resolution": "640x480", "cpu_count": os.cpu_count(),
               "load_average": os.getloadavg(), "configs": []}
    with tempfile.TemporaryDirectory(prefix="record_speed_") as tmp:
        out_dir = Path(tmp)
        for name, depth, codec in configs:
            at30 = run_once(out_dir, frames, fps=30.0, seconds=args.seconds, depth=depth, codec=codec)
            best, steps = margin(out_dir, frames, depth=depth, codec=codec, seconds=args.step_seconds)
            unpaced = run_once(out_dir, frames, fps=None, seconds=0, depth=depth, codec=codec, count=90)
            results["configs"].append({"name": name, "at_30fps": at30, "max_fps_without_drops": best,
                                       "margin_steps": steps, "unpaced_fps": unpaced["achieved_fps"],
                                       "unpaced_cores": unpaced["cores"]})
            print(f"  done: {name}", file=sys.stderr)
    header = (f"{'configuration':32s} {'cpu ms/frame':>12s} {'cores@30fps':>11s} {'drops@30':>8s} {'MB/s@30':>8s} "
              f"{'max fps, 0 drops':>16s} {'unpaced fps':>11s} {'1-core fps':>10s}")
    print(f"recorder speed, 640x480, frames: {origin}; load average {results['load_average'][0]:.2f} "
          f"on {results['cpu_count']} cores")
    print(header)
    print("-" * len(header))
    for c in results["configs"]:
        a = c["at_30fps"]
        one_core = 1000.0 / a["cpu_ms_per_frame"] if a["cpu_ms_per_frame"] else 0.0
        c["one_core_fps_estimate"] = one_core
        print(f"{c['name']:32s} {a['cpu_ms_per_frame']:12.2f} {a['cores']:11.2f} {a['dropped']:8d} "
              f"{a['mb_per_s']:8.1f} {c['max_fps_without_drops']:16.1f} {c['unpaced_fps']:11.1f} {one_core:10.0f}")
    text = json.dumps(results, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
