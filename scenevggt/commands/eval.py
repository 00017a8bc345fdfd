"""`scenevggt eval OUT.mcap --gt IN.mcap`: ATE / RPE (evo's algorithms), reconstruction, object metrics."""

from __future__ import annotations

import argparse
import json

HELP = "evaluate a replay output (or a TUM trajectory) against ground truth: ATE, RPE, reconstruction, objects"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("estimate", help="replay output .mcap, or a TUM trajectory .txt")
    parser.add_argument("--gt", required=True, help="input recording .mcap (ground-truth channels) or TUM .txt")
    parser.add_argument("--align", choices=["sim3", "se3", "none"], default="sim3",
                        help="Umeyama alignment of the estimate (default sim3, as evo_ape -as)")
    parser.add_argument("--max-diff", type=float, default=0.01,
                        help="max timestamp difference for association, s (default 0.01, evo's default)")
    parser.add_argument("--offset", type=float, default=0.0, help="time offset added to the estimate, s")
    parser.add_argument("--pose", choices=["raw", "smoothed", "final"], default="raw",
                        help="estimated pose channel (default raw: the backend poses the map is built with, as "
                             "emitted; final: as the pose graph's last state has them, also reported beside raw)")
    parser.add_argument("--rpe-delta", type=int, default=1, help="RPE frame delta (default 1)")
    parser.add_argument("--recon", action="store_true", help="reconstruction accuracy / completion / Chamfer")
    parser.add_argument("--recon-stride", type=int, default=2, help="GT depth pixel stride (default 2)")
    parser.add_argument("--recon-voxel", type=float, default=0.01, help="GT cloud voxel, m (default 0.01)")
    parser.add_argument("--no-icp", action="store_true", help="skip the ICP refinement of the reconstruction")
    parser.add_argument("--match-radius", type=float, default=0.5, help="object match radius, m (default 0.5)")
    parser.add_argument("--event-window", type=float, default=5.0,
                        help="a change counts as detected up to this many seconds after it happened (default 5)")
    parser.add_argument("--json", metavar="FILE", help="write the metrics as JSON")
    parser.add_argument("--plot", metavar="FILE.png", help="write plots (trajectory, error, object states)")
    parser.add_argument("--html", metavar="FILE.html", help="also write the run's report page (as `scenevggt report`)")
    parser.add_argument("--force", action="store_true", help="overwrite existing --json / --plot / --html files")


def format_report(r: dict) -> str:
    lines = [f"ATE ({r['alignment']}, scale {r['scale']:.6f}, {r['pairs']} pairs of {r['estimate_poses']} poses, "
             f"max dt {r['max_diff_s']} s): RMSE {r['ate_rmse']:.6f} m, mean {r['ate_mean']:.6f}, "
             f"median {r['ate_median']:.6f}, max {r['ate_max']:.6f}",
             f"RPE translation (delta {r['rpe_delta_frames']} frame): RMSE {r['rpe_trans_rmse']:.6f} m, "
             f"mean {r['rpe_trans_mean']:.6f}, max {r['rpe_trans_max']:.6f}",
             f"rotation: ATE RMSE {r['ate_rot_rmse_deg']:.4f} deg (max {r['ate_rot_max_deg']:.4f}), "
             f"RPE RMSE {r['rpe_rot_rmse_deg']:.4f} deg per {r['rpe_delta_frames']} frame"]
    if "final" in r:
        f = r["final"]
        lines.append(f"final trajectory (the raw poses after the run's later loop closures): ATE RMSE "
                     f"{f['ate_rmse']:.6f} m (scale {f['scale']:.6f}, max {f['ate_max']:.6f}), RPE "
                     f"{f['rpe_trans_rmse']:.6f} m, rotation ATE {f['ate_rot_rmse_deg']:.4f} deg, RPE "
                     f"{f['rpe_rot_rmse_deg']:.4f} deg")
    lines += [f"warning: {w}" for w in r.get("warnings", [])]
    if "alignment_warning" in r:
        lines.append(f"warning: {r['alignment_warning']}")
    if "recon_chamfer" in r:
        anchored = " (anchored on the first pose, scale 1)" if r.get("recon_alignment") == "first-pose" else ""
        lines.append(f"reconstruction{anchored}: accuracy {r['recon_accuracy']:.4f} m, completion "
                     f"{r['recon_completion']:.4f} m, Chamfer {r['recon_chamfer']:.4f} m ({r['recon_est_points']} "
                     f"est / {r['recon_gt_points']} GT points)")
    if "objects" in r:
        o = r["objects"]
        seat = "n/a" if o["seat_accuracy"] is None else f"{o['seat_accuracy']:.3f}"
        precision = "n/a" if o.get("seat_free_precision") is None else f"{o['seat_free_precision']:.3f}"
        recall = "n/a" if o.get("seat_free_recall") is None else f"{o['seat_free_recall']:.3f}"
        via = f" (matched after {o['alignment']} alignment)" if o.get("alignment") else ""
        lines.append(f"objects: {o['found']}/{o['gt_objects']} found, {o['missed']} missed, {o['hallucinated']} "
                     f"hallucinated, {o['id_switches']} ID switches; events: {o['events_detected']}/{o['gt_events']} "
                     f"detected, {o['events_missed']} missed, {o['events_false']} false{via}")
        lines.append(f"free seats: agreement {seat} ({o['seat_answers']} GT seats in view); precision {precision} "
                     f"(safety: {o.get('seat_free_called_right', 0)}/{o.get('seat_free_called', 0)} called free are "
                     f"free); recall {recall} (usefulness: {o.get('seat_free_found', 0)}/{o.get('seat_free_gt', 0)} "
                     f"GT-free in view found)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from data_schemas.atomic import AtomicOutput
    from scenevggt.eval.evaluate import EvalOptions, evaluate

    options = EvalOptions(alignment=args.align, max_diff=args.max_diff, offset=args.offset, pose=args.pose,
                          rpe_delta=args.rpe_delta, recon=args.recon, recon_stride=args.recon_stride,
                          recon_voxel_m=args.recon_voxel, icp=not args.no_icp, match_radius_m=args.match_radius,
                          event_window_s=args.event_window)
    outputs = []  # check both targets before the (possibly long) evaluation
    if args.json:
        outputs.append(AtomicOutput(args.json, force=args.force))
    if args.plot:
        outputs.append(AtomicOutput(args.plot, force=args.force))
    if args.html:
        outputs.append(AtomicOutput(args.html, force=args.force))
    try:
        report, ate, timeline = evaluate(args.estimate, args.gt, options)
        print(format_report(report))
        k = 0
        if args.json:
            with open(outputs[k].tmp_path, "w") as f:
                json.dump(report, f, indent=1, sort_keys=True)
            k += 1
        if args.plot:
            from scenevggt.eval.plots import plot_evaluation

            plot_evaluation(outputs[k].tmp_path, ate, timeline)
            k += 1
        if args.html:
            from scenevggt.report import load_report_data, run_report_html, write_page

            write_page(outputs[k].tmp_path, run_report_html(load_report_data(args.estimate, args.gt, options)))
        for out in outputs:
            out.commit()
    finally:
        for out in outputs:
            out.discard()
    return 0
