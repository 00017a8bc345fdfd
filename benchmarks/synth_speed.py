"""How fast `scenevggt synth` renders and writes: end to end, and per stage on a subsample.

Target (issue 3): 600 frames at 640x480 in under 60 s on 2 cores. The table reports wall and CPU time
(CPU > wall means the threads overlapped) and the 1-minute load average, because on a shared machine
other processes steal the cores; compare numbers only from the same machine and load.

One row per scene, measured in the same run: the ideal scene (`--sensor ideal --masks exact`, the
baseline) and the realistic default (`--sensor kinect --masks noisy`). Each end-to-end run starts cold,
as a user's `scenevggt synth` does (the texture cache is emptied first: textures are built inside the
timed run); the per-stage breakdown runs afterwards, with warm caches, and says so.

    python benchmarks/synth_speed.py                      # 600 frames, 640x480, table + JSON
    python benchmarks/synth_speed.py --frames 120 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

import numpy as np

from converters.synthetic import SynthConfig, SyntheticScene, generate_synthetic_mcap
from converters.synthetic.textures import build_atlas
from converters.synthetic.write_mcap import encode_png
from data_schemas.messages import depth_image_metres


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def stages(config: SynthConfig, samples: int, threads: int) -> dict[str, float]:
    """Milliseconds per frame of each stage, on `samples` frames spread over the story (warm caches)."""
    scene = SyntheticScene(config, threads=threads)
    scene.view(0)  # build the Open3D scene and ray grid once
    scene.gain(config.frames - 1)  # meter the auto-exposure up to the end once (a sequential run does it as it goes)
    idx = np.linspace(0, config.frames - 1, samples).astype(int)
    render = png = depth_msg = 0.0
    depth_frames = 0
    for i in idx:
        view, w, _ = _timed(lambda: scene.view(int(i)))
        render += w
        _, w, _ = _timed(lambda: encode_png(view.rgb))
        png += w
        if view.depth is not None:  # a colour frame without depth has no depth message
            _, w, _ = _timed(lambda: depth_image_metres(0, "camera", view.depth).SerializeToString())
            depth_msg += w
            depth_frames += 1
    n = len(idx)
    return {"render_ms": 1000 * render / n, "png_ms": 1000 * png / n,
            "depth_message_ms": 1000 * depth_msg / max(1, depth_frames)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--threads", type=int, default=2, help="Open3D ray-casting threads (default 2)")
    ap.add_argument("--samples", type=int, default=20, help="frames for the per-stage breakdown")
    ap.add_argument("--compression", default="lz4", choices=["lz4", "zstd", "none"])
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" / "synth_speed.json")
    args = ap.parse_args()
    scenes = {"ideal": dict(sensor="ideal", masks="exact"), "realistic": dict(sensor="kinect", masks="noisy")}
    rows = {}
    for name, kind in scenes.items():
        config = SynthConfig(frames=args.frames, width=args.width, height=args.height, **kind)
        build_atlas.cache_clear()  # cold, as a user's run: building the textures is part of it
        load_before = os.getloadavg()[0]
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "synth.mcap"
            _, wall, cpu = _timed(lambda: generate_synthetic_mcap(out, config, compression=args.compression,
                                                                  threads=args.threads))
            size_mb = out.stat().st_size / 1e6
        rows[name] = {
            "sensor": kind["sensor"], "masks": kind["masks"], "wall_s": wall, "cpu_s": cpu,
            "frames_per_s": args.frames / wall, "output_mb": size_mb, "projected_s_for_600": wall * 600 / args.frames,
            "load_average_1min": [load_before, os.getloadavg()[0]],
            "stages_ms_per_frame_warm_caches": stages(config, args.samples, args.threads),
        }
    result = {
        "frames": args.frames, "resolution": f"{args.width}x{args.height}", "threads": args.threads,
        "compression": args.compression, "cpus": os.cpu_count(), "target_s_for_600_frames_640x480": 60.0,
        "end_to_end": "cold (texture cache emptied before each run)", "scenes": rows,
        "realistic_over_ideal_wall": rows["realistic"]["wall_s"] / rows["ideal"]["wall_s"],
        "python": platform.python_version(), "machine": platform.machine(),
    }
    print(f"{'scene':>10} {'frames':>7} {'size':>9} {'wall s':>8} {'cpu s':>8} {'fps':>6} {'MB':>7} "
          f"{'600f proj. s':>12} {'load':>5}")
    for name, r in rows.items():
        print(f"{name:>10} {args.frames:>7} {result['resolution']:>9} {r['wall_s']:8.1f} {r['cpu_s']:8.1f} "
              f"{r['frames_per_s']:6.1f} {r['output_mb']:7.1f} {r['projected_s_for_600']:12.1f} "
              f"{r['load_average_1min'][0]:5.1f}")
    print(f"realistic / ideal wall time: {result['realistic_over_ideal_wall']:.2f} (same run, cold caches)")
    for name, r in rows.items():
        print(f"{name} per frame (warm caches): " + ", ".join(f"{k[:-3]} {v:.1f} ms"
                                                              for k, v in r["stages_ms_per_frame_warm_caches"].items()))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
