"""The rgbd backend against Open3D's dense RGB-D SLAM on a real TUM RGB-D sequence, in the same run.

    python benchmarks/geometry_tum_real.py rgbd_dataset_freiburg1_rpy [--json FILE] [--variant SETTINGS ...]

Ours: the folder converted with the defaults (`scenevggt convert tum`), replayed with the defaults
(`scenevggt replay`), timed end to end (decoding, tracking, map, writing). Open3D: the frame-to-model
KinectFusion-style pipeline (`open3d.t.pipelines.slam`: point-to-plane ICP against a raycast of a TSDF
voxel-block grid, the settings of Open3D's reconstruction example) on the same frames (colour frames with
depth, from the converted file), timed over decoding + tracking + integration + raycasting. Ours is
scored on its raw poses (as emitted, block by block), on the CCMA-smoothed ones it publishes beside them,
and on its final trajectory (the raw poses after the pose graph's later loop closures, written after the
last block: what a TUM-style evaluation of a SLAM system's saved trajectory scores); each `--variant` (config
settings, as `--set` takes them, comma-separated) adds a row of ours replayed with them. All are
evaluated by `scenevggt.eval` (evo's algorithms) against the sequence's ground truth. The machine may be
shared: absolute frames/s are noisy, their ratio within one run is what counts.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def metrics(estimate, reference) -> dict:
    """ATE SE3, ATE Sim3 + scale, RPE (translation, rotation), ATE rotation: the table's columns."""
    from scenevggt.eval.ate import compute_ate, compute_rpe

    se3 = compute_ate(reference, estimate, "se3")
    sim3 = compute_ate(reference, estimate, "sim3")
    rpe = compute_rpe(se3.reference, se3.estimate)
    return {"pairs": se3.pairs, "ate_se3_m": se3.stats["rmse"], "ate_se3_max_m": se3.stats["max"],
            "ate_sim3_m": sim3.stats["rmse"], "sim3_scale": sim3.alignment.scale,
            "rpe_trans_m": rpe.stats["rmse"], "rpe_rot_deg": rpe.rotation_stats["rmse"],
            "ate_rot_deg": se3.rotation_stats["rmse"]}


def run_ours(recording: Path, work: Path, sets: list[str] | None = None) -> dict:
    from scenevggt.config import load_config
    from scenevggt.eval.trajectory_io import load_trajectory
    from scenevggt.replay.options import ReplayOptions
    from scenevggt.replay.runner import replay
    from data_schemas import topics as T
    from data_schemas.reader import McapFile

    out = work / "ours.mcap"
    options = ReplayOptions(force=True, progress=False)
    config = load_config(None, sets=sets or [])
    t0 = time.perf_counter()
    summary = replay(recording, out, config, options)
    wall = time.perf_counter() - t0
    diags = [m.message for m in McapFile(out).messages([T.DIAGNOSTICS])]
    return {"trajectory": load_trajectory(out, "raw"), "smoothed": load_trajectory(out, "smoothed"),
            "final": load_trajectory(out, "final"),
            "frames": summary.frames_processed, "wall_s": wall,
            "failures": int(diags[-1].get("geometry.odometry_failures", 0)) if diags else 0,
            "colour_only": sum(len(d.get("geometry.colour_only_frames", [])) for d in diags)}


def run_open3d(recording: Path) -> dict:
    """Open3D's dense SLAM (examples/python/t_reconstruction_system/dense_slam.py settings) on the CPU."""
    import open3d as o3d
    import open3d.core as o3c
    from data_schemas.frames import FrameSource
    from scenevggt.eval.trajectory import Trajectory

    device = o3c.Device("CPU:0")
    voxel_size, block_count, depth_max, depth_min, depth_diff, trunc = 3.0 / 512, 40000, 3.0, 0.1, 0.07, 8.0
    T = o3c.Tensor(np.eye(4), o3c.float64)
    model = input_frame = raycast = None
    stamps, poses, lost = [], [], 0
    t0 = time.perf_counter()
    for f in FrameSource(recording, load_instances=False, undistort=True):  # the frames our replay sees
        if f.depth is None:
            continue  # the baseline needs depth for every frame it tracks
        depth = o3d.t.geometry.Image(o3c.Tensor(np.nan_to_num(np.asarray(f.depth, np.float32), nan=0.0)))
        colour = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(f.rgb, dtype=np.float32) / np.float32(255)))
        if model is None:
            K = o3c.Tensor((f.depth_intrinsics or f.intrinsics).K, o3c.float64)
            model = o3d.t.pipelines.slam.Model(voxel_size, 16, block_count, T, device)
            input_frame = o3d.t.pipelines.slam.Frame(depth.rows, depth.columns, K, device)
            raycast = o3d.t.pipelines.slam.Frame(depth.rows, depth.columns, K, device)
        input_frame.set_data_from_image("depth", depth)
        input_frame.set_data_from_image("color", colour)
        if poses:
            result = model.track_frame_to_model(input_frame, raycast, 1.0, depth_max, depth_diff)
            if np.isfinite(result.fitness) and result.fitness > 0:
                T = T @ result.transformation
            else:
                lost += 1
        poses.append(T.cpu().numpy().copy())
        stamps.append(f.timestamp_ns * 1e-9)
        model.update_frame_pose(len(poses) - 1, T)
        model.integrate(input_frame, 1.0, depth_max, trunc)
        model.synthesize_model_frame(raycast, 1.0, depth_min, depth_max, trunc, False)
    wall = time.perf_counter() - t0
    return {"trajectory": Trajectory.from_matrices(np.array(stamps), np.stack(poses)), "frames": len(poses),
            "wall_s": wall, "failures": lost, "colour_only": 0}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sequence", help="a TUM RGB-D folder (rgb.txt, depth.txt, groundtruth.txt)")
    parser.add_argument("--json", default=str(REPO / "benchmarks" / "results" / "geometry_tum_real.json"))
    parser.add_argument("--variant", action="append", default=[], metavar="SECTION.KEY=VALUE[,...]",
                        help="also run ours with these config settings, as one more row of the same run "
                             "(e.g. geometry.rgbd_shutter_realign_px=0); repeatable")
    args = parser.parse_args()
    from scenevggt.eval.trajectory_io import load_trajectory

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        recording = work / "input.mcap"
        subprocess.run([sys.executable, "-m", "scenevggt", "convert", "tum", args.sequence, "-o", str(recording)],
                       check=True, stdout=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(REPO)})
        gt = load_trajectory(recording, "gt")
        ours = run_ours(recording, work)
        smoothed_poses, final_poses = ours.pop("smoothed"), ours.pop("final")
        rows = {"ours (rgbd)": ours, "ours, CCMA-smoothed": {**ours, "trajectory": smoothed_poses},
                "ours, final trajectory": {**ours, "trajectory": final_poses}}
        for variant in args.variant:
            row = run_ours(recording, work, re.split(r",(?![^\[]*\])", variant))  # not the commas of a [list]
            variant_final = row.pop("final")
            row.pop("smoothed")
            rows[f"ours {variant}"] = row
            rows[f"ours {variant}, final"] = {**row, "trajectory": variant_final}
        rows["Open3D dense SLAM"] = run_open3d(recording)
    report = {"sequence": str(args.sequence), "machine": platform.processor() or platform.machine(),
              "cpus": os.cpu_count(), "rows": {}}
    width = max(20, *(len(name) for name in rows))
    header = (f"{'method':<{width}} {'frames':>6} {'ATE SE3 m':>10} {'ATE Sim3 m':>10} {'scale':>7} {'RPE m':>8} "
              f"{'RPE deg':>8} {'ATE rot deg':>11} {'fails':>5} {'frames/s':>8}")
    print(header)
    for name, r in rows.items():
        m = metrics(r.pop("trajectory"), gt)
        r.update(m, fps=r["frames"] / r["wall_s"])
        report["rows"][name] = r
        print(f"{name:<{width}} {r['frames']:>6} {m['ate_se3_m']:>10.4f} {m['ate_sim3_m']:>10.4f} {m['sim3_scale']:>7.3f} "
              f"{m['rpe_trans_m']:>8.4f} {m['rpe_rot_deg']:>8.3f} {m['ate_rot_deg']:>11.3f} {r['failures']:>5} "
              f"{r['fps']:>8.2f}")
    ratio = report["rows"]["ours (rgbd)"]["fps"] / report["rows"]["Open3D dense SLAM"]["fps"]
    report["fps_ratio"] = ratio
    print(f"frames/s ratio ours / Open3D: {ratio:.2f}x (same run)")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=1, sort_keys=True))
    os.replace(tmp, out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
