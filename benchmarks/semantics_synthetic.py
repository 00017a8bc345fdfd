"""Semantic targets on the synthetic scene, through the real pipeline (FrameSource -> build_pipeline).

    python benchmarks/semantics_synthetic.py [--input S.mcap | --frames 300] [--backend rgbd] [--oracle]

Prints: ID switches of static objects, how the GT changes were handled (blocks from "old place back in
view" to REMOVED), free-seat agreement over blocks with a seat in view, the share of a block's time
spent in the semantic stage, and the mean time per semantic sub-stage (diagnostics).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--input", help="a synthetic recording (default: render one)")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--backend", default="rgbd")
    p.add_argument("--oracle", action="store_true", help="GT geometry instead of the backend (semantics alone)")
    p.add_argument("--block-size", type=int, default=None)
    p.add_argument("--keyframes", type=int, default=None)
    args = p.parse_args(argv)

    from scenevggt.config import PipelineConfig
    from scenevggt.pipeline.factory import build_pipeline
    from scenevggt.semantics.config import SemanticsConfig
    from scenevggt.eval.semantic_scoring import score_pipeline_on_recording

    path = args.input
    tmp = None
    if path is None:
        from converters.synthetic.config import SynthConfig
        from converters.synthetic.write_mcap import generate_synthetic_mcap

        tmp = tempfile.TemporaryDirectory()
        path = os.path.join(tmp.name, "synthetic.mcap")
        generate_synthetic_mcap(path, SynthConfig(frames=args.frames, width=args.width, height=args.height))
    config = PipelineConfig(semantics=SemanticsConfig(segmenter="recorded"))
    config.geometry.backend = args.backend
    if args.block_size:
        config.geometry.block_size = args.block_size
    if args.keyframes:
        config.geometry.keyframes = args.keyframes
    if args.oracle:
        from scenevggt.semantics.oracle_pipeline import OraclePipeline

        pipeline = OraclePipeline(config)
    else:
        pipeline = build_pipeline(config)
    t0 = time.perf_counter()
    score, diags = score_pipeline_on_recording(path, pipeline, progress=True)
    wall = time.perf_counter() - t0
    print(f"input {path}: {len(diags)} blocks in {wall:.1f} s ({'oracle geometry' if args.oracle else args.backend})")
    print(f"ID switches of static objects: {len(score.id_switches)} {score.id_switches or ''}; merges: "
          f"{len(score.merges)}")
    for c in score.changes:
        print(f"GT {c.kind} of object {c.gt_object_id}: old ids {sorted(c.old_output_ids)}, place back in view at "
              f"block {c.back_in_view_block}, REMOVED at block {c.removed_block} "
              f"(delay {c.removal_delay_blocks} blocks); new ids {sorted(c.new_output_ids)} alive={c.new_alive_at_end}")
    print(f"free-seat answers equal GT in {score.seat_blocks_agreeing}/{score.seat_blocks} blocks with a seat in view "
          f"({100 * score.seat_agreement:.1f} %); failed blocks {score.seat_blocks_failed}")
    print(f"free-seat precision (safety) {score.seat_free_called_right}/{score.seat_free_called}, recall (usefulness) "
          f"{score.seat_free_found}/{score.seat_free_gt}")
    keys = sorted({k for d in diags for k in d if k.startswith("semantics.") and k.endswith("_s")})
    if diags and "block.total_s" in diags[0]:
        total = np.array([d["block.total_s"] for d in diags])
        sem = np.array([d.get("semantics.stage_s", 0.0) for d in diags])
        print(f"block time mean {total.mean():.3f} s; semantic stage mean {sem.mean():.3f} s = "
              f"{100 * sem.sum() / total.sum():.1f} % of block time")
    for k in keys:
        print(f"  {k:32s} mean {np.mean([d.get(k, 0.0) for d in diags]):.4f} s")
    pts = [d.get("semantics.memory_points", 0.0) for d in diags]
    print(f"object memory: max {max(pts):.0f} points held, {max(d.get('semantics.objects', 0) for d in diags):.0f} "
          f"objects")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
