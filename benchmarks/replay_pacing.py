"""Pacing accuracy of `replay --rate R`: |actual - scheduled| feed time per frame (median, p99, max).

Writes a small 30 Hz recording, replays it at each rate with a pass-through pipeline (so the numbers are
the pacer's, not a model's), and prints a table plus one JSON line. Targets at rate 1: median < 1 ms,
p99 < 5 ms.

    python benchmarks/replay_pacing.py [--frames 150] [--rates 1,2] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np


from data_schemas import topics as T
from data_schemas.messages import calibration, compressed_image
from data_schemas.records import CameraIntrinsics
from data_schemas.writer import McapWriter
from scenevggt.config import PipelineConfig
from scenevggt.replay import ReplayOptions, replay

PERIOD_NS = 33_333_333


class PassThrough:
    """Returns nothing per frame: the replay loop's own cost only."""

    def push(self, frame):
        return None

    def finish(self):
        return None


def make_recording(path: Path, frames: int) -> None:
    intr = CameraIntrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)
    ok, png = cv2.imencode(".png", np.zeros((48, 64, 3), np.uint8))
    t0 = 1_700_000_000_000_000_000
    with McapWriter(path, {"source_format": "benchmark"}) as w:
        w.write(T.COLOR_CALIBRATION, calibration(t0, T.CAMERA_FRAME, intr), t0)
        for i in range(frames):
            t = t0 + i * PERIOD_NS
            w.write(T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, png.tobytes(), "png"), t)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--rates", default="1,2")
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        rec = Path(d) / "in.mcap"
        make_recording(rec, args.frames)
        for rate in (float(r) for r in args.rates.split(",")):
            out = Path(d) / f"out_{rate}.mcap"
            s = replay(rec, out, PipelineConfig(), ReplayOptions(rate=rate, progress=False), pipeline=PassThrough())
            late = np.abs(np.array(s.lateness_ns, dtype=np.float64)) / 1e6
            expected = (args.frames - 1) * PERIOD_NS / 1e9 / rate
            rows.append({"rate": rate, "frames": args.frames, "median_ms": float(np.median(late)),
                         "p99_ms": float(np.percentile(late, 99)), "max_ms": float(late.max()),
                         "wall_s": s.wall_s, "expected_s": expected})
    print(f"{'rate':>5} {'frames':>6} {'median ms':>10} {'p99 ms':>8} {'max ms':>8} {'wall s':>8} {'data s':>8}")
    for r in rows:
        print(f"{r['rate']:>5g} {r['frames']:>6d} {r['median_ms']:>10.3f} {r['p99_ms']:>8.3f} {r['max_ms']:>8.3f} "
              f"{r['wall_s']:>8.3f} {r['expected_s']:>8.3f}")
    one = next((r for r in rows if r["rate"] == 1.0), None)
    verdict = {"median_lt_1ms": one["median_ms"] < 1.0, "p99_lt_5ms": one["p99_ms"] < 5.0} if one else {}
    result = {"benchmark": "replay_pacing", "results": rows, "targets_rate1": verdict}
    print(json.dumps(result))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
