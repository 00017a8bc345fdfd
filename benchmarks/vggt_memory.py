"""Peak memory and time per VGGT forward: lean (only the layers the heads read) vs all 24 layers kept.

CPU (default): a small 24-layer configuration with random weights at 140x196; peak = the rise of the process's
peak RSS during one forward, each measurement in a fresh subprocess so runs cannot share memory.
GPU (`--device cuda --full`): the full VGGT-1B at 518x392 with random weights (or `--weights`),
peak = torch.cuda.max_memory_allocated, next to the published aggregator-only H100 numbers.

    python benchmarks/vggt_memory.py                       # CPU table, S = 1..32
    python benchmarks/vggt_memory.py --device cuda --full  # GPU, S up to 64
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

import torch

from scenevggt.model import VGGT, VGGTConfig
from scenevggt.model.inference import autocast_dtype

# README "Runtime and GPU Memory": aggregator only, one H100, Flash Attention 3.
PUBLISHED = {1: (0.04, 1.88), 2: (0.05, 2.07), 4: (0.07, 2.45), 8: (0.11, 3.23), 10: (0.14, 3.63),
             20: (0.31, 5.58), 50: (1.04, 11.41), 100: (3.12, 21.15), 200: (8.75, 40.63)}
CPU_CONFIG = dict(patch_embed="conv", embed_dim=128, depth=24, num_heads=4, camera_trunk_depth=1, camera_num_heads=4,
                  dpt_features=32, dpt_out_channels=(16, 32, 64, 64), track_features=32, track_hidden_size=64,
                  track_dpt_out_channels=(16, 32, 64, 64))


def _rss_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


def _reset_peak_rss() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _random_init_(model: torch.nn.Module) -> None:
    """Cheap finite weights for a model materialised with to_empty (timing and memory only)."""
    with torch.no_grad():
        for name, p in model.named_parameters():
            if name.endswith("norm1.weight") or name.endswith("norm2.weight") or name.endswith("norm.weight"):
                p.fill_(1.0)
            else:
                p.normal_(0.0, 0.02)
        model.camera_head.pose_branch.fc2.bias[7:] += 1.0


def build_model(cfg: VGGTConfig, device: str, weights: str | None, weights_dtype: str, keep_all: bool) -> VGGT:
    with torch.device("meta"):
        model = VGGT(cfg, keep_all_layers=keep_all)
    if weights:
        from scenevggt.model.weights import load_weights
        load_weights(model, weights)
        model = model.to(device)
    else:
        model = model.to_empty(device=device)
        _random_init_(model)
    if weights_dtype == "bf16":
        model.aggregator.to(torch.bfloat16)
    return model.eval()


def forward_fn(model: VGGT, images: torch.Tensor, part: str, precision: str, keep_all: bool):
    dtype = autocast_dtype(images.device, precision)

    def run():
        with torch.inference_mode():
            if dtype != torch.float32:
                with torch.autocast(images.device.type, dtype=dtype):
                    return _call(model, images, part, keep_all)
            return _call(model, images, part, keep_all)
    return run


def _call(model: VGGT, images: torch.Tensor, part: str, keep_all: bool):
    if part == "aggregator":
        keep = None if keep_all else model.config.needed_layers()
        return model.aggregator(images[None], keep=keep)
    return model(images, keep_all_layers=keep_all)


def measure_cpu_one(args, frames: int, keep_all: bool) -> dict:
    torch.set_num_threads(args.threads)
    cfg = VGGTConfig(**CPU_CONFIG)
    model = build_model(cfg, "cpu", None, "fp32", keep_all)
    images = torch.rand(frames, 3, args.height, args.width, generator=torch.Generator().manual_seed(0))
    run = forward_fn(model, images, args.part, "fp32", keep_all)
    base = _rss_kb("VmRSS")
    ok = _reset_peak_rss()
    t0 = time.perf_counter()
    out = run()
    first = time.perf_counter() - t0
    peak = (_rss_kb("VmHWM") - base) * 1024 if ok else None
    del out
    times = [first]
    for _ in range(args.repeats - 1):
        t0 = time.perf_counter()
        del_out = run()
        times.append(time.perf_counter() - t0)
        del del_out
    return {"frames": frames, "keep_all_layers": keep_all, "time_s": statistics.median(times),
            "peak_bytes": peak, "times_s": times}


def measure_cuda(args, model_lean: VGGT, model_all: VGGT, frames: int, keep_all: bool) -> dict:
    model = model_all if keep_all else model_lean
    images = torch.rand(frames, 3, args.height, args.width, device="cuda")
    run = forward_fn(model, images, args.part, args.precision, keep_all)
    try:
        run()  # warm-up (kernel selection, caches)
        torch.cuda.synchronize()
        torch.cuda.empty_cache()
        torch.cuda.reset_peak_memory_stats()
        times = []
        for _ in range(args.repeats):
            torch.cuda.synchronize()
            t0 = time.perf_counter()
            out = run()
            torch.cuda.synchronize()
            times.append(time.perf_counter() - t0)
            del out
        peak = torch.cuda.max_memory_allocated()
    except torch.cuda.OutOfMemoryError:
        torch.cuda.empty_cache()
        return {"frames": frames, "keep_all_layers": keep_all, "time_s": None, "peak_bytes": None, "oom": True}
    return {"frames": frames, "keep_all_layers": keep_all, "time_s": statistics.median(times), "peak_bytes": peak,
            "times_s": times}


def print_table(rows: list[dict], gpu: bool) -> None:
    by = {(r["frames"], r["keep_all_layers"]): r for r in rows}
    head = f"{'S':>4} | {'lean time s':>11} | {'lean peak GB':>12} | {'all-24 time s':>13} | {'all-24 peak GB':>14} | " \
           f"{'peak ratio':>10}"
    if gpu:
        head += f" | {'published s / GB (agg., H100)':>29}"
    print(head)
    print("-" * len(head))
    for s in sorted({r["frames"] for r in rows}):
        lean, full = by.get((s, False), {}), by.get((s, True), {})

        def fmt(r, key, scale=1.0, width=11):
            v = r.get(key)
            return f"{'OOM' if r.get('oom') else '-':>{width}}" if v is None else f"{v / scale:>{width}.3f}"
        ratio = (lean["peak_bytes"] / full["peak_bytes"]) if lean.get("peak_bytes") and full.get("peak_bytes") else None
        line = (f"{s:>4} | {fmt(lean, 'time_s')} | {fmt(lean, 'peak_bytes', 1e9, 12)} | "
                f"{fmt(full, 'time_s', 1, 13)} | {fmt(full, 'peak_bytes', 1e9, 14)} | "
                f"{'-' if ratio is None else f'{ratio:.2f}':>10}")
        if gpu:
            pub = PUBLISHED.get(s)
            line += f" | {'' if pub is None else f'{pub[0]:.2f} / {pub[1]:.2f}':>29}"
        print(line)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    ap.add_argument("--full", action="store_true", help="full VGGT-1B (GPU); default is the small CPU config")
    ap.add_argument("--frames", default=None, help="comma list; default 1,2,4,8,16,32 (CPU) or up to 64 (GPU)")
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--part", default=None, choices=["aggregator", "forward"],
                    help="time the aggregator only (as published) or the whole forward without tracks")
    ap.add_argument("--precision", default="auto", help="GPU autocast: auto, bf16, fp16, fp32")
    ap.add_argument("--weights-dtype", default="bf16", choices=["fp32", "bf16"], help="GPU aggregator weights")
    ap.add_argument("--weights", default=None, help="optional checkpoint instead of random weights")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=str(REPO / "benchmarks" / "results" / "vggt_memory.json"))
    ap.add_argument("--_child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    gpu = args.device == "cuda"
    args.height = args.height or (392 if gpu else 140)
    args.width = args.width or (518 if gpu else 196)
    args.part = args.part or ("aggregator" if gpu else "forward")

    if args._child:  # one CPU measurement in a fresh process
        frames, keep_all = args._child.split(":")
        print(json.dumps(measure_cpu_one(args, int(frames), keep_all == "1")))
        return 0

    frames = [int(f) for f in args.frames.split(",")] if args.frames else (
        [1, 2, 4, 8, 16, 20, 32, 50, 64] if gpu else [1, 2, 4, 8, 16, 32])
    rows: list[dict] = []
    if gpu:
        if not torch.cuda.is_available():
            print("CUDA is not available", file=sys.stderr)
            return 2
        cfg = VGGTConfig() if args.full else VGGTConfig(**CPU_CONFIG)
        lean = build_model(cfg, "cuda", args.weights, args.weights_dtype, keep_all=False)
        keep = lean  # the same weights serve both variants: keep_all is a forward argument
        weights_gb = torch.cuda.memory_allocated() / 1e9
        print(f"model on GPU: {weights_gb:.2f} GB ({torch.cuda.get_device_name()}), "
              f"{args.height}x{args.width}, part={args.part}, precision={autocast_dtype('cuda', args.precision)}")
        for s in frames:
            for keep_all in (False, True):
                r = measure_cuda(args, lean, keep, s, keep_all)
                rows.append(r)
                print(json.dumps(r), flush=True)
        meta = {"device": torch.cuda.get_device_name(), "weights_gb": weights_gb}
    else:
        cfg = VGGTConfig(**CPU_CONFIG)
        for s in frames:
            for keep_all in (False, True):
                cmd = [sys.executable, __file__, "--_child", f"{s}:{int(keep_all)}", "--height", str(args.height),
                       "--width", str(args.width), "--part", args.part, "--repeats", str(args.repeats),
                       "--threads", str(args.threads)]
                env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}
                res = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
                r = json.loads(res.stdout.strip().splitlines()[-1])
                rows.append(r)
                print(json.dumps(r), flush=True)
        meta = {"device": platform.processor() or platform.machine(), "threads": args.threads}
    print()
    print_table(rows, gpu)
    lean_peaks = [r for r in rows if not r["keep_all_layers"] and r.get("peak_bytes")]
    full_peaks = {r["frames"]: r["peak_bytes"] for r in rows if r["keep_all_layers"] and r.get("peak_bytes")}
    savings = [1 - r["peak_bytes"] / full_peaks[r["frames"]] for r in lean_peaks if r["frames"] in full_peaks]
    if savings:
        print(f"\npeak memory saved by keeping only layers {cfg.needed_layers()}: "
              f"{100 * min(savings):.0f}% .. {100 * max(savings):.0f}%")
    out = {"meta": {**meta, "torch": torch.__version__, "config": cfg.to_dict(), "height": args.height,
                    "width": args.width, "part": args.part, "full": args.full,
                    "published_h100_aggregator": PUBLISHED}, "rows": rows}
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
