"""How fast is `scenevggt convert tum` compared with copying the folder?

Generates a TUM-format sequence (640x480 PNG colour with camera-like texture, 16-bit x5000 depth with
holes, 100 Hz ground truth) in a temp dir, then in the same run times `cp -r` of it and the conversion
with and without `--no-verify`, and `--no-verify` with each chunk compression (lz4 / none / zstd).
Everything reads from the page cache and writes into it (no fsync), for cp and for us alike.
Targets: --no-verify at >= 0.5x the copy speed; verify >= 150 frames/s on 2 cores.
Two "floor" rows read and decode exactly what the converter must (depth PNG -> metres; with verify also the
colour proof) on the same threads, writing nothing: no conversion can beat them, so they show how much of
the target is reachable at all on this machine.

    python benchmarks/convert_speed.py --frames 300 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np


from converters.image_files import load_color, load_depth_png
from converters.parallel import default_workers, ordered_map
from converters.progress import set_progress
from converters.tum.convert import TumOptions, convert_tum, depth_to_metres

T0 = 1_305_031_102.0  # a fr1-like epoch


def _textures(rng: np.random.Generator, h: int, w: int) -> list[np.ndarray]:
    """Smooth shapes + sensor noise, so PNGs are about the size of real Kinect frames (~0.5 MB)."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    out = []
    for k in range(4):
        base = np.stack([128 + 90 * np.sin(xx / (23 + 7 * k) + c) * np.cos(yy / (31 + 5 * k) - c) for c in (0, 1, 2)],
                        axis=-1)
        base += rng.normal(0, 5.0, size=base.shape)
        out.append(np.clip(base, 0, 255).astype(np.uint8))
    return out


def make_sequence(root: Path, frames: int, seed: int = 0) -> int:
    """Write rgb/, depth/, rgb.txt, depth.txt, groundtruth.txt; returns total bytes."""
    rng = np.random.default_rng(seed)
    h, w = 480, 640
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    textures = _textures(rng, h, w)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    rgb_lines, depth_lines = [], []
    for i in range(frames):
        t = T0 + i / 30.0
        td = t + 0.004 + 0.002 * np.sin(i)
        colour = np.roll(textures[i % len(textures)], shift=(i * 3, i * 5), axis=(0, 1))
        cv2.imwrite(str(root / f"rgb/{t:.6f}.png"), colour)
        metres = 1.5 + 0.8 * (xx / w) + 0.3 * np.sin(yy / 60.0 + i / 10.0)
        metres += rng.normal(0, 0.0015, size=metres.shape)
        raw = (np.round(metres * 1000) * 5).astype(np.uint16)  # Kinect mm, times 5 as in the TUM PNGs
        raw[(rng.random((h // 8, w // 8)) < 0.2).repeat(8, 0).repeat(8, 1)] = 0  # blocky holes like Kinect
        cv2.imwrite(str(root / f"depth/{td:.6f}.png"), raw)
        rgb_lines.append(f"{t:.6f} rgb/{t:.6f}.png")
        depth_lines.append(f"{td:.6f} depth/{td:.6f}.png")
    header = "# {}\n# file: 'rgbd_dataset_freiburg1_bench.bag'\n# timestamp filename\n"
    (root / "rgb.txt").write_text(header.format("color images") + "\n".join(rgb_lines) + "\n")
    (root / "depth.txt").write_text(header.format("depth maps") + "\n".join(depth_lines) + "\n")
    gt = ["# ground truth trajectory", "# file: 'rgbd_dataset_freiburg1_bench.bag'", "# timestamp tx ty tz qx qy qz qw"]
    for k in range(int(frames / 30.0 * 100) + 10):
        t = T0 - 0.05 + k / 100.0
        a = 0.01 * k
        gt.append(f"{t:.4f} {np.cos(a):.4f} {np.sin(a):.4f} 1.5000 0.0000 0.0000 {np.sin(a / 2):.4f} {np.cos(a / 2):.4f}")
    (root / "groundtruth.txt").write_text("\n".join(gt) + "\n")
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def time_copy(src: Path, dst: Path) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of `cp -r`."""
    shutil.rmtree(dst, ignore_errors=True)
    cpu = _cpu(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(["cp", "-r", str(src), str(dst)], check=True)
    elapsed = time.perf_counter() - start
    cpu = _cpu(resource.RUSAGE_CHILDREN) - cpu
    shutil.rmtree(dst)
    return elapsed, cpu


def time_convert(src: Path, out: Path, *, verify: bool, compression: str,
                 workers: int | None) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds of all threads, output bytes) of one conversion."""
    if out.exists():
        out.unlink()
    cpu = _cpu(resource.RUSAGE_SELF)
    start = time.perf_counter()
    convert_tum(src, out, TumOptions(verify=verify, compression=compression, workers=workers))
    elapsed = time.perf_counter() - start
    cpu = _cpu(resource.RUSAGE_SELF) - cpu
    size = out.stat().st_size
    out.unlink()
    return elapsed, cpu, size


def time_cli(src: Path, out: Path, *, verify: bool) -> tuple[float, float, int]:
    """(wall, CPU, output bytes) of `scenevggt convert tum` in a fresh process: includes start-up and imports."""
    if out.exists():
        out.unlink()
    argv = [sys.executable, "-m", "scenevggt.cli", "convert", "tum", str(src), "-o", str(out)]
    cpu = _cpu(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv + ([] if verify else ["--no-verify"]), check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, cwd=Path(__file__).resolve().parents[1])
    elapsed = time.perf_counter() - start
    cpu = _cpu(resource.RUSAGE_CHILDREN) - cpu
    size = out.stat().st_size
    out.unlink()
    return elapsed, cpu, size


def time_decode_floor(src: Path, *, verify: bool, workers: int | None) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of only the reading and decoding a conversion cannot skip."""
    jobs = [("depth", p) for p in sorted((src / "depth").glob("*.png"))]
    if verify:
        jobs += [("color", p) for p in sorted((src / "rgb").glob("*.png"))]

    def work(job: tuple[str, Path]) -> int:
        kind, path = job
        if kind == "color":
            return load_color(path, str(path), True).width
        return int(depth_to_metres(load_depth_png(path, str(path))).shape[0])

    cpu = _cpu(resource.RUSAGE_SELF)
    start = time.perf_counter()
    for _ in ordered_map(work, jobs, workers=workers):
        pass
    return time.perf_counter() - start, _cpu(resource.RUSAGE_SELF) - cpu


def _fastest(runs: list[tuple]) -> tuple:
    """The run with the least wall time, whole: its wall and CPU times belong together (not two minima)."""
    return min(runs, key=lambda r: r[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frames to generate (>= 300 for the targets)")
    parser.add_argument("--repeat", type=int, default=2, help="runs of each timing; the best is reported")
    parser.add_argument("--workers", type=int, default=None, help="converter threads (default: all cores)")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the results as JSON")
    parser.add_argument("--tmp", type=Path, default=None, help="folder for the temp data (default: system temp)")
    args = parser.parse_args(argv)
    set_progress(False)  # the bars would only add noise to the timings

    with tempfile.TemporaryDirectory(prefix="convert_speed_", dir=args.tmp) as tmp:
        tmp = Path(tmp)
        src = tmp / "rgbd_dataset_freiburg1_bench"
        print(f"generating {args.frames} frames ...", file=sys.stderr)
        input_bytes = make_sequence(src, args.frames)
        copies = [time_copy(src, tmp / "copy") for _ in range(args.repeat)]
        copy_s, copy_cpu = _fastest(copies)
        rows = []
        workers = args.workers or default_workers()
        cases = [("verify", True, "lz4"), ("--no-verify", False, "lz4"), ("--no-verify", False, "none"),
                 ("--no-verify", False, "zstd"), ("verify", True, "none")]
        for label, verify, compression in cases:
            runs = [time_convert(src, tmp / "out.mcap", verify=verify, compression=compression, workers=args.workers)
                    for _ in range(args.repeat)]
            elapsed, cpu, size = _fastest(runs)
            rows.append({"mode": label, "compression": compression, "seconds": elapsed, "output_bytes": size,
                         "cpu_seconds": cpu, "cpu_ms_per_frame": cpu / args.frames * 1e3,
                         "frames_per_s_if_cores_idle": args.frames / cpu * min(workers, 2),
                         "frames_per_s": args.frames / elapsed, "input_MB_per_s": input_bytes / elapsed / 1e6,
                         "speed_vs_copy": copy_s / elapsed})
        for verify in (True, False):
            runs = [time_cli(src, tmp / "cli.mcap", verify=verify) for _ in range(args.repeat)]
            elapsed, cpu, size = _fastest(runs)
            rows.append({"mode": "CLI " + ("verify" if verify else "--no-verify") + " lz4 (new process)",
                         "compression": "lz4", "seconds": elapsed, "output_bytes": size, "cpu_seconds": cpu,
                         "cpu_ms_per_frame": cpu / args.frames * 1e3,
                         "frames_per_s_if_cores_idle": args.frames / cpu * min(workers, 2),
                         "frames_per_s": args.frames / elapsed, "input_MB_per_s": input_bytes / elapsed / 1e6,
                         "speed_vs_copy": copy_s / elapsed})
        for verify in (False, True):
            runs = [time_decode_floor(src, verify=verify, workers=args.workers) for _ in range(args.repeat)]
            elapsed, cpu = _fastest(runs)
            rows.append({"mode": "floor: decode only" + (" +verify" if verify else ""), "compression": "-",
                         "seconds": elapsed, "output_bytes": 0, "cpu_seconds": cpu,
                         "cpu_ms_per_frame": cpu / args.frames * 1e3,
                         "frames_per_s_if_cores_idle": args.frames / cpu * min(workers, 2),
                         "frames_per_s": args.frames / elapsed, "input_MB_per_s": input_bytes / elapsed / 1e6,
                         "speed_vs_copy": copy_s / elapsed})

    result = {
        "frames": args.frames, "input_bytes": input_bytes, "copy_seconds": copy_s, "copy_cpu_seconds": copy_cpu,
        "copy_MB_per_s": input_bytes / copy_s / 1e6, "copy_frames_per_s": args.frames / copy_s, "workers": workers,
        "cpus_usable": len(os.sched_getaffinity(0)), "machine": platform.platform(), "python": platform.python_version(),
        "load_average": os.getloadavg(), "results": rows, "page_cache": "warm (input just written)",
        "timing": "fastest of --repeat runs; wall and CPU from that run",
        "targets": {
            "no_verify_vs_copy>=0.5": next(r for r in rows if r["mode"] == "--no-verify" and
                                           r["compression"] == "lz4")["speed_vs_copy"] >= 0.5,
            "verify_frames_per_s>=150": next(r for r in rows if r["mode"] == "verify" and
                                             r["compression"] == "lz4")["frames_per_s"] >= 150,
        },
    }
    print(f"{args.frames} frames, {input_bytes / 1e6:.1f} MB input, {workers} workers, "
          f"{result['cpus_usable']} usable cores, load average {result['load_average'][0]:.1f}")
    print(f"{'operation':<36}{'seconds':>9}{'frames/s':>10}{'MB/s in':>9}{'x copy':>8}{'output MB':>11}"
          f"{'CPU ms/frame':>14}")
    print(f"{'cp -r':<36}{copy_s:>9.3f}{args.frames / copy_s:>10.1f}{input_bytes / copy_s / 1e6:>9.1f}{1.0:>8.2f}"
          f"{input_bytes / 1e6:>11.1f}{copy_cpu / args.frames * 1e3:>14.2f}")
    for r in rows:
        name = r["mode"] if r["mode"].startswith(("floor", "CLI")) else f"convert {r['mode']} {r['compression']}"
        print(f"{name:<36}{r['seconds']:>9.3f}{r['frames_per_s']:>10.1f}{r['input_MB_per_s']:>9.1f}"
              f"{r['speed_vs_copy']:>8.2f}{r['output_bytes'] / 1e6:>11.1f}{r['cpu_ms_per_frame']:>14.2f}")
    print("(wall times depend on what else runs: compare rows of one run; CPU ms/frame is load-independent-ish;\n"
          " each row is the fastest of --repeat runs, its wall and CPU time from that same run;\n"
          " warm page cache: the input was just written, so every row, cp -r included, reads it from memory;\n"
          " CLI rows include interpreter start-up and imports, ~0.4 s; floor rows write nothing)")
    print("targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in result["targets"].items()))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
