"""The paper's pipeline on a GPU: VGGT-1B geometry backend, frames/s and peak GPU memory per block.

Renders the synthetic scene into memory, then replays it through the pipeline (vggt backend, metric
scale from the scene's depth, recorded masks so the track head runs as in the paper). Per block it
reports wall time and torch.cuda.max_memory_allocated / reserved (peak stats reset before each block).
Without --weights the full-size model gets random weights: speed and memory are those of VGGT-1B,
poses are meaningless (ATE is printed only with real weights).

    python benchmarks/geometry_vggt_gpu.py --weights /path/to/VGGT-1B/model.safetensors
    python benchmarks/geometry_vggt_gpu.py --keyframes 10          # the authors' k = n (20-frame lists)
    python benchmarks/geometry_vggt_gpu.py --tiny --device cpu --frames 12   # smoke test, no GPU
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from geometry_common import REPO, SynthConfig, ate_rmse, synthetic_frames

TINY = dict(patch_embed="conv", embed_dim=64, depth=3, num_heads=2, camera_trunk_depth=1, camera_num_heads=2,
            dpt_features=16, dpt_out_channels=(8, 16, 32, 32), head_layers=(0, 1, 1, 2), track_features=16,
            track_hidden_size=32, track_dpt_out_channels=(8, 16, 32, 32))


def build_model(args):
    import torch

    from scenevggt.model import VGGT, VGGTConfig

    if args.weights:
        from scenevggt.model.weights import load_vggt

        model, _ = load_vggt(args.weights, VGGTConfig(**TINY) if args.tiny else None, device=args.device)
        return model
    torch.manual_seed(0)
    with torch.device(args.device):
        model = VGGT(VGGTConfig(**TINY) if args.tiny else VGGTConfig())
    return model.eval()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--weights", help="VGGT-1B checkpoint (.safetensors / .pt); random weights without it")
    p.add_argument("--device", default="cuda")
    p.add_argument("--frames", type=int, default=120)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--block-size", type=int, default=10)
    p.add_argument("--keyframes", type=int, default=1)
    p.add_argument("--segmenter", default="recorded", choices=["none", "recorded"])
    p.add_argument("--tiny", action="store_true", help="a tiny random model (CPU smoke test)")
    p.add_argument("--json", default=str(REPO / "benchmarks" / "results" / "geometry_vggt_gpu.json"))
    args = p.parse_args()

    import torch

    from scenevggt.config import PipelineConfig
    from scenevggt.geometry.config import GeometryConfig
    from scenevggt.pipeline.factory import build_pipeline
    from scenevggt.semantics.config import SemanticsConfig

    cuda = args.device.startswith("cuda")
    if cuda and not torch.cuda.is_available():
        raise SystemExit("no CUDA device: use --device cpu --tiny for a smoke test")
    frames = list(synthetic_frames(SynthConfig(frames=args.frames, width=args.width, height=args.height),
                                   with_instances=args.segmenter == "recorded"))
    model = build_model(args)
    config = PipelineConfig(geometry=GeometryConfig(backend="vggt", block_size=args.block_size,
                                                    keyframes=args.keyframes),
                            semantics=SemanticsConfig(segmenter=args.segmenter), device=args.device,
                            threads=min(os.cpu_count() or 2, 8))
    pipeline = build_pipeline(config, model=model)
    blocks, results = [], []
    t_block = time.perf_counter()
    if cuda:
        torch.cuda.reset_peak_memory_stats()
    t_all = time.perf_counter()
    for i, f in enumerate(frames):
        r = pipeline.push(f)
        if r is None and i == len(frames) - 1:
            r = pipeline.finish()
        if r is None:
            continue
        if cuda:
            torch.cuda.synchronize()
        now = time.perf_counter()
        row = {"block": r.block_index, "frames": len(r.frames), "list_frames": r.diagnostics["block.list_frames"],
               "wall_s": now - t_block, "model_s": r.diagnostics.get("geometry.backend_model_s", float("nan")),
               "semantics_s": r.diagnostics.get("semantics.stage_s", 0.0)}
        if cuda:
            row["peak_allocated_gb"] = torch.cuda.max_memory_allocated() / 2**30
            row["peak_reserved_gb"] = torch.cuda.max_memory_reserved() / 2**30
            torch.cuda.reset_peak_memory_stats()
        blocks.append(row)
        results.append(r)
        print(json.dumps(row))
        t_block = now
    wall = time.perf_counter() - t_all
    steady = blocks[1:] or blocks
    summary = {
        "device": torch.cuda.get_device_name() if cuda else "cpu", "random_weights": not args.weights,
        "tiny": args.tiny, "frames": len(frames), "resolution": [args.width, args.height],
        "block_size": args.block_size, "keyframes": args.keyframes, "segmenter": args.segmenter,
        "fps_overall": len(frames) / wall,
        "fps_steady": sum(b["frames"] for b in steady) / sum(b["wall_s"] for b in steady),
        "median_block_s": statistics.median(b["wall_s"] for b in steady),
        "median_model_s": statistics.median(b["model_s"] for b in steady),
        "blocks": blocks,
    }
    if cuda:
        summary["max_peak_allocated_gb"] = max(b["peak_allocated_gb"] for b in blocks)
        summary["peak_allocated_gb_first_vs_last"] = [blocks[0]["peak_allocated_gb"], blocks[-1]["peak_allocated_gb"]]
    if args.weights:
        gt = np.array([f.gt_T_world_camera[:3, 3] for f in frames])
        est = np.array([p.T_world_camera_raw[:3, 3] for r in results for p in r.frames])
        summary["ate_se3_m"] = ate_rmse(est, gt)
        summary["ate_sim3_m"] = ate_rmse(est, gt, with_scale=True)
    print(json.dumps({k: v for k, v in summary.items() if k != "blocks"}, indent=1))
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    with open(args.json, "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
