"""`scenevggt diff A.mcap B.mcap`: channel-by-channel comparison of two replay outputs, exit 0 / 1."""

from __future__ import annotations

import argparse
import json

HELP = "compare two replay outputs channel by channel (exit 0 within tolerance, 1 otherwise)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from scenevggt.diff import Tolerances

    d = Tolerances()
    parser.add_argument("a", help="first output .mcap (the reference, e.g. a golden file)")
    parser.add_argument("b", help="second output .mcap")
    parser.add_argument("--align", choices=["none", "se3", "sim3"], default="none",
                        help="align B's trajectory onto A's before comparing poses (default none)")
    parser.add_argument("--chamfer", action="store_true", help="also compute the map's Chamfer distance")
    parser.add_argument("--json", metavar="FILE", help="write the full report as JSON ('-' = stdout)")
    parser.add_argument("--html", metavar="FILE.html", help="also write a page with both runs on the same axes "
                                                             "and the out-of-tolerance items (overwrites)")
    parser.add_argument("--tol-trans", type=float, default=d.trans_m, help=f"max pose translation, m ({d.trans_m})")
    parser.add_argument("--tol-rot-deg", type=float, default=d.rot_deg, help=f"max pose rotation, deg ({d.rot_deg})")
    parser.add_argument("--tol-points", type=float, default=d.points,
                        help=f"relative map point count difference ({d.points})")
    parser.add_argument("--tol-chamfer", type=float, default=d.chamfer_m, help=f"Chamfer, m ({d.chamfer_m})")
    parser.add_argument("--tol-object-pos", type=float, default=d.object_pos_m,
                        help=f"object position change, m ({d.object_pos_m})")
    parser.add_argument("--tol-object-confidence", type=float, default=d.object_confidence,
                        help=f"object confidence change ({d.object_confidence})")
    parser.add_argument("--tol-object-changes", type=int, default=d.object_changes,
                        help=f"object / event / seat differences allowed per section ({d.object_changes})")
    parser.add_argument("--tol-event-time", type=float, default=d.event_time_s,
                        help=f"seconds an event may move and still match ({d.event_time_s})")
    parser.add_argument("--tol-instance-pixels", type=float, default=d.instance_pixels,
                        help=f"fraction of differing instance-id pixels, worst frame ({d.instance_pixels})")


def tolerances_from_args(args: argparse.Namespace):
    from scenevggt.diff import Tolerances

    return Tolerances(trans_m=args.tol_trans, rot_deg=args.tol_rot_deg, points=args.tol_points,
                      chamfer_m=args.tol_chamfer, object_pos_m=args.tol_object_pos,
                      object_confidence=args.tol_object_confidence, object_changes=args.tol_object_changes,
                      event_time_s=args.tol_event_time, instance_pixels=args.tol_instance_pixels)


def format_report(report) -> str:
    lines = [f"A: {report.a}", f"B: {report.b}"]
    for s in report.sections:
        lines.append(f"[{'ok' if s.ok else 'DIFF'}] {s.name}: {s.summary}")
        lines += [f"    {item}" for item in s.lines]
    if report.metadata_differences:
        lines.append(f"metadata: {len(report.metadata_differences)} differences (informational)")
        for key, va, vb in report.metadata_differences[:30]:
            lines.append(f"    {key}: {va!r} -> {vb!r}")
    if report.ignored_channels:
        lines.append(f"ignored (not deterministic): {', '.join(report.ignored_channels)}")
    lines.append("RESULT: within tolerance" if report.ok else "RESULT: DIFFERENT (outside tolerance)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from data_schemas.atomic import AtomicOutput
    from scenevggt.diff import diff_files

    report = diff_files(args.a, args.b, tolerances_from_args(args), align=args.align, chamfer=args.chamfer)
    if args.json == "-":
        print(json.dumps(report.to_dict(), indent=1, sort_keys=True, default=float))
    else:
        print(format_report(report))
        if args.json:
            out = AtomicOutput(args.json, force=True)
            try:
                with open(out.tmp_path, "w") as f:
                    json.dump(report.to_dict(), f, indent=1, sort_keys=True, default=float)
                out.commit()
            except BaseException:
                out.discard()
                raise
    if args.html:
        from scenevggt.report import load_report_data, write_html
        from scenevggt.report.diff_page import diff_report_html

        write_html(args.html, diff_report_html(load_report_data(args.a), load_report_data(args.b), report), force=True)
    return 0 if report.ok else 1
