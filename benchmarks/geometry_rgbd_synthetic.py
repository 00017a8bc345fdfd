"""rgbd backend on the synthetic scene: ATE (clean and phone-like depth), frames/s and time per stage.

Frames are rendered into memory first (rendering is not timed); then the pipeline runs on them
in this process with config.threads threads. Per-stage times come from BlockResult.diagnostics.

    python benchmarks/geometry_rgbd_synthetic.py                 # 300 frames 640x480, clean + phone depth
    python benchmarks/geometry_rgbd_synthetic.py --segmenter recorded
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from geometry_common import REPO, SynthConfig, ate_rmse, synthetic_frames


def run_once(frames, args) -> dict:
    from scenevggt.config import PipelineConfig
    from scenevggt.pipeline.factory import build_pipeline
    from scenevggt.semantics.config import SemanticsConfig

    config = PipelineConfig(semantics=SemanticsConfig(segmenter=args.segmenter), threads=args.threads)
    pipeline = build_pipeline(config)
    results = []
    t0 = time.perf_counter()
    for f in frames:
        r = pipeline.push(f)
        if r is not None:
            results.append(r)
    last = pipeline.finish()
    if last is not None:
        results.append(last)
    wall = time.perf_counter() - t0
    gt = np.array([f.gt_T_world_camera[:3, 3] for f in frames])
    raw = np.array([p.T_world_camera_raw[:3, 3] for r in results for p in r.frames])
    smoothed = np.array([p.T_world_camera_smoothed[:3, 3] for r in results for p in r.frames])
    stages: dict[str, float] = {}
    for r in results:
        for k, v in r.diagnostics.items():
            if k.endswith("_s"):
                stages[k] = stages.get(k, 0.0) + v
    n = len(frames)
    return {
        "frames": n, "blocks": len(results), "wall_s": wall, "fps": n / wall,
        "ate_se3_raw_m": ate_rmse(raw, gt), "ate_se3_smoothed_m": ate_rmse(smoothed, gt),
        "ate_sim3_raw_m": ate_rmse(raw, gt, with_scale=True),
        "odometry_failures": results[-1].diagnostics.get("geometry.odometry_failures", 0.0),
        "ms_per_frame": {k: 1000 * v / n for k, v in sorted(stages.items())},
        "ms_per_block": {k: 1000 * v / len(results) for k, v in sorted(stages.items())},
        "map_voxels": results[-1].diagnostics["map.voxels"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--segmenter", default="none", choices=["none", "recorded"])
    p.add_argument("--only", choices=["clean", "phone"], default=None)
    p.add_argument("--json", default=str(REPO / "benchmarks" / "results" / "geometry_rgbd_synthetic.json"))
    args = p.parse_args()
    import cv2

    cv2.setNumThreads(args.threads)
    report = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "runs": {}}
    for name, phone in (("clean", False), ("phone", True)):
        if args.only and args.only != name:
            continue
        cfg = SynthConfig(frames=args.frames, width=args.width, height=args.height, phone_depth=phone)
        frames = list(synthetic_frames(cfg, with_instances=args.segmenter == "recorded"))
        out = run_once(frames, args)
        report["runs"][name] = out
        print(f"{name:5s} depth: {out['frames']} frames {args.width}x{args.height}: {out['fps']:.1f} frames/s, "
              f"ATE se3 raw {100 * out['ate_se3_raw_m']:.2f} cm, smoothed {100 * out['ate_se3_smoothed_m']:.2f} cm "
              f"(sim3 {100 * out['ate_sim3_raw_m']:.2f} cm), odometry failures {out['odometry_failures']:.0f}")
        print("   ms/frame: " + ", ".join(f"{k} {v:.1f}" for k, v in out["ms_per_frame"].items()))
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    with open(args.json, "w") as f:
        json.dump(report, f, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
