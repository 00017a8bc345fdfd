"""Semantic targets on the synthetic scene, through the real pipeline (FrameSource -> build_pipeline).

    python benchmarks/semantics_synthetic.py [--input S.mcap | --frames 300] [--sizes 320x240,640x480]
        [--seeds 0,1,2] [--sensor kinect|ideal] [--masks noisy|exact] [--poses rgbd|gt] [--backend rgbd]
        [--mask-bleed PX] [--depth-noise S]

The scene is rendered as `scenevggt synth` / the demo render it by default: the Kinect-like sensor model
and noisy instance masks (a real segmenter's misses, flicker, boundaries, class confusion, false
positives). `--poses gt` replays it with the recording's ground-truth poses and its recorded depth
(scenevggt.testing.oracle_pipeline), so whatever fails there is the semantic stage's; `--poses rgbd`
runs the real pipeline with the geometry backend.

Per run (one rendered scene per seed and size): GT objects found (covered by some output id) and output
ids linked to no GT object; ID switches of static objects; false removals (a "removed" event for an
object that never changed); the latency of each scripted change (blocks from "old place back in view"
to the old id REMOVED); free-seat answers right per GT chair in view (and whole blocks right, and the
free-seat precision: of the seats called free, the share that are a free chair); the share of block time
spent in the semantic stage. Output ids are linked to GT objects through the pixels, so no trajectory
alignment is involved. `--mask-bleed` dilates the recorded masks by that many pixels (at 320x240; scaled
with the width). Prints a table and writes benchmarks/results/semantics_synthetic.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np



class BleedingSegmenter:
    """The recording's masks, dilated: their border pixels hold the depth of whatever lies behind."""

    name = "recorded+bleed"

    def __init__(self, inner, bleed_px_at_320: float) -> None:
        self.inner, self.bleed = inner, bleed_px_at_320

    def segment(self, frame):
        import cv2

        from scenevggt.semantics.masks import InstanceMask

        px = int(round(self.bleed * frame.rgb.shape[1] / 320))
        out = self.inner.segment(frame)
        if px <= 0:
            return out
        kernel = np.ones((2 * px + 1, 2 * px + 1), np.uint8)
        return [InstanceMask(cv2.dilate(m.mask.astype(np.uint8), kernel).astype(bool), m.class_name, m.score)
                for m in out]


def run_one(path: str, args) -> dict:
    from scenevggt.config import PipelineConfig
    from scenevggt.pipeline.factory import build_pipeline
    from scenevggt.semantics.config import SemanticsConfig
    from scenevggt.semantics.recorded import RecordedSegmenter
    from scenevggt.eval.semantic_scoring import score_pipeline_on_recording
    from scenevggt.semantics.stage import SemanticStage

    config = PipelineConfig(semantics=SemanticsConfig(segmenter="recorded"))
    config.geometry.backend = args.backend
    if args.block_size:
        config.geometry.block_size = args.block_size
    if args.keyframes:
        config.geometry.keyframes = args.keyframes
    segmenter = BleedingSegmenter(RecordedSegmenter(), args.mask_bleed) if args.mask_bleed > 0 else None
    if args.poses == "gt":
        from scenevggt.testing.oracle_pipeline import OraclePipeline

        pipeline = OraclePipeline(config)
        if segmenter is not None:
            pipeline.stage = SemanticStage(config.semantics, config.seed, segmenter)
    else:
        stage = SemanticStage(config.semantics, config.seed, segmenter) if segmenter is not None else None
        pipeline = build_pipeline(config) if stage is None else _pipeline_with(config, stage)
    t0 = time.perf_counter()
    score, diags = score_pipeline_on_recording(path, pipeline, progress=args.progress)
    wall = time.perf_counter() - t0
    total = sum(d.get("block.total_s", 0.0) for d in diags)
    sem = sum(d.get("semantics.stage_s", 0.0) for d in diags)
    changes = [{"kind": c.kind, "gt": c.gt_object_id, "old_ids": sorted(c.old_output_ids),
                "back_in_view_block": c.back_in_view_block, "removed_block": c.removed_block,
                "latency_blocks": c.removal_delay_blocks, "new_ids": sorted(c.new_output_ids),
                "new_alive_at_end": c.new_alive_at_end} for c in score.changes]
    return {"blocks": len(diags), "wall_s": wall,
            "id_switches_static": len(score.id_switches),
            "id_switches": {str(k): sorted(v) for k, v in score.id_switches.items()},
            "merges": len(score.merges), "false_removals": len(score.false_removals),
            "false_removal_detail": score.false_removals, "changes": changes,
            "seat_blocks": score.seat_blocks, "seat_agreement": score.seat_agreement,
            "seat_blocks_failed": score.seat_blocks_failed,
            "seat_free_precision": (score.seat_free_called_right / score.seat_free_called
                                    if score.seat_free_called else None),
            "seat_free_recall": score.seat_free_found / score.seat_free_gt if score.seat_free_gt else None,
            "gt_objects": score.gt_objects, "found": score.gt_objects_found, "unlinked": score.unlinked_outputs,
            "seat_chairs": score.seat_chairs, "seat_chairs_right": score.seat_chairs_right,
            "semantic_share": sem / total if total else None,
            "objects_max": max((d.get("semantics.objects", 0) for d in diags), default=0)}


def _pipeline_with(config, stage):
    from scenevggt.pipeline.scenevggt_pipeline import SceneVGGTPipeline

    return SceneVGGTPipeline(config, semantic_stage=stage)


def _latency(changes: list[dict]) -> str:
    return ",".join(f"{c['kind'][:3]}={'-' if c['latency_blocks'] is None else c['latency_blocks']}" for c in changes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--input", help="a synthetic recording (default: render one per seed and size)")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--sizes", default="320x240,640x480")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--depth-noise", type=float, default=None, help="relative depth noise of the rendered scene")
    p.add_argument("--sensor", choices=["kinect", "ideal"], default="kinect", help="the scene's sensor model")
    p.add_argument("--masks", choices=["noisy", "exact"], default="noisy", help="the scene's recorded masks")
    p.add_argument("--poses", choices=["rgbd", "gt"], default="rgbd",
                   help="rgbd: the geometry backend's poses; gt: the recording's ground truth (semantics alone)")
    p.add_argument("--mask-bleed", type=float, default=0.0, help="dilate masks by this many px (at 320 wide)")
    p.add_argument("--backend", default="rgbd")
    p.add_argument("--block-size", type=int, default=None)
    p.add_argument("--keyframes", type=int, default=None)
    p.add_argument("--label", default="", help="tag stored with the results (e.g. before / after)")
    p.add_argument("--progress", action="store_true")
    p.add_argument("--scene-cache", metavar="DIR",
                   help="keep the rendered scenes in DIR and reuse them (named by size, seed, sensor, masks, frames)")
    p.add_argument("--json", default=os.path.join(os.path.dirname(__file__), "results", "semantics_synthetic.json"))
    args = p.parse_args(argv)

    runs = []
    if args.input:
        runs.append(({"input": args.input}, args.input, None))
    else:
        for size in args.sizes.split(","):
            w, h = (int(v) for v in size.lower().split("x"))
            for seed in (int(s) for s in args.seeds.split(",")):
                runs.append(({"size": f"{w}x{h}", "seed": seed}, None, (w, h, seed)))
    rows = []
    print(f"poses {args.poses}, sensor {args.sensor}, masks {args.masks}, {args.frames} frames")
    print(f"{'run':14s} {'blocks':>6s} {'found':>6s} {'unlnk':>5s} {'idsw':>4s} {'merge':>5s} {'falserm':>7s} "
          f"{'latency':>11s} {'chairs ok':>13s} {'blocks ok':>10s} {'freeprec':>8s} {'sem%':>5s}", flush=True)
    for key, path, spec in runs:
        tmp = None
        if path is None:
            from converters.synthetic.config import SynthConfig
            from converters.synthetic.write_mcap import generate_synthetic_mcap

            w, h, seed = spec
            name = f"{w}x{h}_s{seed}_{args.sensor}_{args.masks}_{args.frames}_dn{args.depth_noise}.mcap"
            if args.scene_cache:
                os.makedirs(args.scene_cache, exist_ok=True)
                path = os.path.join(args.scene_cache, name)
            else:
                tmp = tempfile.TemporaryDirectory()
                path = os.path.join(tmp.name, name)
            if not os.path.exists(path):
                generate_synthetic_mcap(path, SynthConfig(seed=seed, frames=args.frames, width=w, height=h,
                                                          depth_noise=args.depth_noise, sensor=args.sensor,
                                                          masks=args.masks))
        r = {**key, **run_one(path, args)}
        rows.append(r)
        name = key.get("input") or f"{key['size']} s{key['seed']}"
        share = "-" if r["semantic_share"] is None else f"{100 * r['semantic_share']:.1f}"
        chairs = f"{100 * r['seat_chairs_right'] / max(1, r['seat_chairs']):5.1f}%/{r['seat_chairs']:<3d}"
        prec = "-" if r["seat_free_precision"] is None else f"{r['seat_free_precision']:.2f}"
        print(f"{name:14s} {r['blocks']:6d} {r['found']:3d}/{r['gt_objects']:<2d} {r['unlinked']:5d} "
              f"{r['id_switches_static']:4d} {r['merges']:5d} {r['false_removals']:7d} {_latency(r['changes']):>11s} "
              f"{chairs:>13s} {100 * r['seat_agreement']:5.1f}%/{r['seat_blocks']:<3d} {prec:>8s} {share:>5s}",
              flush=True)
        if tmp is not None:
            tmp.cleanup()
    lat = [c["latency_blocks"] for r in rows for c in r["changes"]]
    print(f"total: ID switches {sum(r['id_switches_static'] for r in rows)}, false removals "
          f"{sum(r['false_removals'] for r in rows)}, changes within 2 blocks "
          f"{sum(1 for v in lat if v is not None and 0 <= v <= 2)}/{len(lat)}, chairs in view answered right "
          f"{100 * sum(r['seat_chairs_right'] for r in rows) / max(1, sum(r['seat_chairs'] for r in rows)):.1f}%, "
          f"blocks right {100 * np.mean([r['seat_agreement'] for r in rows]):.1f}%, max semantic share "
          f"{100 * max((r['semantic_share'] or 0) for r in rows):.1f}%")
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    out = {"label": args.label, "frames": args.frames, "backend": args.backend, "poses": args.poses,
           "sensor": args.sensor, "masks": args.masks,
           "mask_bleed": args.mask_bleed, "depth_noise": args.depth_noise, "runs": rows}
    tmp_json = args.json + ".tmp"
    with open(tmp_json, "w") as f:
        json.dump(out, f, indent=1, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
    os.replace(tmp_json, args.json)
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
