"""Batch replay scaling: 4 recordings one after another vs. the `local` engine vs. the `ray` engine.

Renders N small synthetic recordings, then, in the same run and each in a fresh process (imports and, for
Ray, starting a local Ray instance included, as a user would pay them):
  sequential  one process replays the recordings one after another (a lone replay's default 2 threads)
  local       `scenevggt batch replay --engine local` (one task per core, 1 thread each)
  ray         `scenevggt batch replay --engine ray` (a local Ray instance started by the command)
Targets (issue 17): local wall <= 0.6x sequential; ray wall <= local wall + 5 s. From the measured
per-session time it projects the wall time of a 1000-session suite on N GPU nodes.
On a shared machine the numbers are noisy: only the ratios within one run mean anything.

    python benchmarks/batch_scaling.py [--sessions 4 --frames 60 --width 160 --height 120] [--repeat 1]
        [--session-s S --gpus-per-node 8]   # project with a per-session time measured elsewhere (e.g. vggt)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

FLAGS = ["--segmenter", "recorded"]
SEQUENTIAL = """
import sys, time
from scenevggt.cli import main
for i, path in enumerate(sys.argv[2:]):
    assert main(["replay", path, "-o", f"{sys.argv[1]}/{i}.mcap", "--no-progress", "--force", *FLAGS]) == 0
"""


def _timed(cmd: list[str], env: dict[str, str], cpu: list[float]) -> float:
    """Wall seconds; appends the CPU seconds (user + system) of the process and its reaped descendants."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])}...: exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}")
    return wall


def project(per_session_s: float, sessions: int, nodes: int, slots_per_node: int, startup_s: float) -> float:
    """Waves of `nodes * slots_per_node` sessions at a time, plus the fixed start-up cost."""
    return startup_s + math.ceil(sessions / (nodes * slots_per_node)) * per_session_s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=4)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each configuration (the best counts)")
    ap.add_argument("--no-ray", action="store_true", help="skip the ray engine")
    ap.add_argument("--session-s", type=float, help="per-session time for the projection (default: measured)")
    ap.add_argument("--gpus-per-node", type=int, default=8, help="sessions at once per node (one per GPU)")
    ap.add_argument("--suite", type=int, default=1000, help="sessions in the projected suite")
    ap.add_argument("--json", help="write the results here (default benchmarks/results/batch_scaling.json)")
    args = ap.parse_args()

    from converters.synthetic import SynthConfig, generate_synthetic_mcap

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    with tempfile.TemporaryDirectory(prefix="batch-scaling-") as tmp:
        root = Path(tmp)
        inputs = []
        for seed in range(args.sessions):
            path = root / f"s{seed}.mcap"
            generate_synthetic_mcap(path, SynthConfig(seed=seed, frames=args.frames, width=args.width,
                                                      height=args.height))
            inputs.append(str(path))
        walls: dict[str, list[float]] = {"sequential": [], "local": [], "ray": []}
        cpus: dict[str, list[float]] = {"sequential": [], "local": [], "ray": []}
        per_session: list[float] = []
        for k in range(args.repeat):
            (root / "seq").mkdir(exist_ok=True)
            code = SEQUENTIAL.replace("*FLAGS", ", ".join(repr(f) for f in FLAGS))
            walls["sequential"].append(_timed([sys.executable, "-c", code, str(root / "seq"), *inputs], env,
                                              cpus["sequential"]))
            for engine in ("local", "ray"):
                if engine == "ray" and args.no_ray:
                    continue
                out = root / f"{engine}{k}"
                walls[engine].append(_timed([sys.executable, "-m", "scenevggt", "batch", "replay", *inputs, "-o",
                                             str(out), "--engine", engine, "--no-eval", "--no-progress", *FLAGS],
                                            env, cpus[engine]))
                if engine == "local":
                    rows = json.loads((out / "summary.json").read_text())["inputs"]
                    per_session += [r["wall_s"] for r in rows]
    best = {k: min(v) for k, v in walls.items() if v}
    ratio = best["local"] / best["sequential"]
    overhead = best["ray"] - best["local"] if "ray" in best else None
    session_s = args.session_s or sum(per_session) / len(per_session)
    startup_s = max(0.0, overhead) if overhead is not None else 0.0
    nodes = [1, 2, 4, 8, 16, 32, 64, 128]
    projection = [{"nodes": n, "wall_s": project(session_s, args.suite, n, args.gpus_per_node, startup_s)}
                  for n in nodes]

    print(f"batch scaling, {args.sessions} synthetic sessions x {args.frames} frames at {args.width}x{args.height}, "
          f"{os.cpu_count()} CPUs (shared machine: compare within this run only), best of {args.repeat}")
    print(f"{'configuration':<12} {'wall s':>8} {'vs sequential':>14} {'CPU s':>7}   all walls")
    for name, wall in best.items():
        print(f"{name:<12} {wall:>8.1f} {wall / best['sequential']:>13.2f}x {min(cpus[name]):>7.1f}   "
              + ", ".join(f"{w:.1f}" for w in walls[name]))
    print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"target local <= 0.6x sequential: {ratio:.2f}x -> {'PASS' if ratio <= 0.6 else 'FAIL'}")
    if overhead is not None:
        print(f"target ray overhead <= 5 s over local: {overhead:+.1f} s -> {'PASS' if overhead <= 5 else 'FAIL'}")
    source = "given" if args.session_s else "measured (local engine, mean task wall)"
    print(f"\nprojection: {args.suite} sessions of {session_s:.1f} s ({source}), {args.gpus_per_node} at once per "
          f"node (one per GPU), + {startup_s:.1f} s start-up; ideal waves, no stragglers or data staging")
    print(f"{'nodes':>6} {'wall':>10} {'speed-up':>9}")
    for row in projection:
        print(f"{row['nodes']:>6} {row['wall_s'] / 3600:>9.2f}h {projection[0]['wall_s'] / row['wall_s']:>8.1f}x")

    result = {"benchmark": "batch_scaling", "machine": platform.node(), "cpus": os.cpu_count(),
              "sessions": args.sessions, "frames": args.frames, "size": [args.width, args.height],
              "walls_s": walls, "cpu_s": cpus, "best_s": best, "loadavg_1min_end": os.getloadavg()[0], "local_vs_sequential": ratio, "ray_overhead_s": overhead,
              "per_session_s": session_s, "projection": projection,
              "targets": {"local_le_0.6x": ratio <= 0.6, "ray_overhead_le_5s": overhead is None or overhead <= 5}}
    path = Path(args.json) if args.json else REPO / "benchmarks" / "results" / "batch_scaling.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
