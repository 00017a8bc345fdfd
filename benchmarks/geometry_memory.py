"""Host memory of a long run: peak RSS for 300 vs 3000 frames of the synthetic scene (bounded-memory check).

Each length runs in a fresh subprocess that renders frames one at a time and feeds them straight to
the pipeline (results are dropped, as a replay drops them after writing); the child reports its
ru_maxrss. A longer recording stretches the same story (slower motion), so the scene extent is equal.

    python benchmarks/geometry_memory.py                       # 300 and 3000 frames at 320x240
    python benchmarks/geometry_memory.py --lengths 300 1000 --width 640 --height 480
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

from geometry_common import REPO, SynthConfig, synthetic_frames


def child(frames: int, width: int, height: int, segmenter: str) -> None:
    from scenevggt.config import PipelineConfig
    from scenevggt.pipeline.factory import build_pipeline
    from scenevggt.semantics.config import SemanticsConfig

    pipeline = build_pipeline(PipelineConfig(semantics=SemanticsConfig(segmenter=segmenter)))
    t0 = time.perf_counter()
    voxels = 0.0
    rss_after_first_block = None
    for f in synthetic_frames(SynthConfig(frames=frames, width=width, height=height),
                              with_instances=segmenter == "recorded"):
        r = pipeline.push(f)
        if r is not None:
            voxels = r.diagnostics["map.voxels"]
            if rss_after_first_block is None:
                rss_after_first_block = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    r = pipeline.finish()
    if r is not None:
        voxels = r.diagnostics["map.voxels"]
    print(json.dumps({"frames": frames, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "rss_after_first_block_mb": rss_after_first_block, "map_voxels": voxels,
                      "wall_s": time.perf_counter() - t0}))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--lengths", type=int, nargs="+", default=[300, 3000])
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--segmenter", default="none", choices=["none", "recorded"])
    p.add_argument("--child", type=int, help=argparse.SUPPRESS)
    p.add_argument("--json", default=str(REPO / "benchmarks" / "results" / "geometry_memory.json"))
    args = p.parse_args()
    if args.child:
        child(args.child, args.width, args.height, args.segmenter)
        return
    runs = []
    for n in args.lengths:
        out = subprocess.run([sys.executable, __file__, "--child", str(n), "--width", str(args.width), "--height",
                              str(args.height), "--segmenter", args.segmenter], capture_output=True, text=True,
                             check=True, env={**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "2")})
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
        r = runs[-1]
        print(f"{n:5d} frames: peak RSS {r['peak_rss_mb']:.0f} MB (after block 1: {r['rss_after_first_block_mb']:.0f} MB), "
              f"map {r['map_voxels']:.0f} voxels, {r['wall_s']:.0f} s")
    growth = runs[-1]["peak_rss_mb"] / runs[0]["peak_rss_mb"] - 1
    print(f"peak RSS growth {runs[0]['frames']} -> {runs[-1]['frames']} frames: {100 * growth:+.1f} %")
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    with open(args.json, "w") as f:
        json.dump({"width": args.width, "height": args.height, "segmenter": args.segmenter, "runs": runs,
                   "growth": growth}, f, indent=1)


if __name__ == "__main__":
    main()
