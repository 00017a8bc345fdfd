"""One evaluation run: trajectory metrics always, reconstruction and objects when asked / available."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from data_schemas import topics as T
from data_schemas.reader import McapFile
from data_schemas.timeline import GROUND_TRUTH_TOPICS, OUTPUT_TOPICS, read_timeline

from .alignment import Alignment
from .ate import AteResult, compute_ate, compute_rpe
from .conditioning import alignment_conditioning, anchor_on_first_pose
from .objects import evaluate_objects
from .trajectory import Trajectory
from .trajectory_io import load_trajectory


@dataclass
class EvalOptions:
    alignment: str = "sim3"
    max_diff: float = 0.01
    offset: float = 0.0
    pose: str = "raw"  # which estimated pose channel of an MCAP (raw / smoothed / final)
    rpe_delta: int = 1
    recon: bool = False
    recon_stride: int = 2
    recon_voxel_m: float = 0.01
    icp: bool = True
    match_radius_m: float = 0.5
    event_window_s: float = 5.0


#: On metric input a Sim3 scale this far from 1 means the Sim3 ATE hides drift (issue 11).
SCALE_WARNING_TOLERANCE = 0.05


def scale_warning(alignment: str, scale: float, metric: bool) -> str | None:
    """A warning when a Sim3 alignment had to rescale a trajectory that should already be metric."""
    if alignment != "sim3" or not metric or abs(scale - 1.0) <= SCALE_WARNING_TOLERANCE:
        return None
    return (f"Sim3 scale {scale:.3f} is {abs(scale - 1.0):.0%} from 1 on metric input (sensor depth): the Sim3 ATE "
            f"hides scale drift; compare --align se3")


def object_alignment(alignment: str, ate: AteResult, metric: bool, ill_conditioned: bool = False) -> Alignment:
    """The transform that takes estimated objects and seats into the GT world for matching.

    The trajectory's own alignment, except on metric input, where the objects are metric already:
    - Sim3 becomes the SE3 (rotation + translation) fit of the same pairs: a scale fitted to a drifting
      trajectory (0.7-0.9 on the realistic demo) shrinks the room towards the trajectory's centre and
      moves objects 2-3 m away out of the match radius;
    - an ill-conditioned fit (a hand-held camera that turns on the spot: positions clustered) determines
      no rotation, and a rotation fitted to drift misplaces objects 3 m away by half a metre; then, as for
      the reconstruction, the estimate is anchored on its first pose (scale 1), the frame the pipeline
      builds its world in."""
    if not metric or alignment == "none":
        return ate.alignment
    if ill_conditioned:  # undoes the ATE's alignment (scale included) to reach the raw first pose
        return anchor_on_first_pose(ate.reference, ate.estimate, ate.alignment)
    if alignment == "se3":
        return ate.alignment
    from .alignment import align_positions

    return align_positions(ate.estimate_raw_positions, ate.reference.positions, "se3")


def _trajectory_metrics(gt: Trajectory, est: Trajectory, options: EvalOptions) -> tuple[AteResult, dict[str, Any]]:
    ate = compute_ate(gt, est, options.alignment, options.max_diff, options.offset)
    rpe = compute_rpe(ate.reference, ate.estimate, options.rpe_delta)
    return ate, {
        "alignment": options.alignment, "scale": ate.alignment.scale, "max_diff_s": options.max_diff,
        "pairs": ate.pairs, "estimate_poses": ate.estimate_poses,
        **{f"ate_{k}": v for k, v in ate.stats.items() if k != "sse"},
        "rpe_delta_frames": rpe.delta, "rpe_pairs": rpe.pairs,
        **{f"rpe_trans_{k}": v for k, v in rpe.stats.items() if k != "sse"},
        **{f"ate_rot_{k}_deg": v for k, v in ate.rotation_stats.items() if k != "sse"},
        **{f"rpe_rot_{k}_deg": v for k, v in rpe.rotation_stats.items() if k != "sse"},
    }


def _is_mcap(path: Path) -> bool:
    return path.suffix.lower() not in (".txt", ".tum", ".csv")


def evaluate(estimate: str | os.PathLike, ground_truth: str | os.PathLike,
             options: EvalOptions | None = None) -> tuple[dict[str, Any], AteResult, list | None]:
    """Returns (JSON-able report, the ATE result for plots, the estimate's object timeline or None)."""
    options = options or EvalOptions()
    est_path, gt_path = Path(estimate), Path(ground_truth)
    est = load_trajectory(est_path, options.pose)
    gt = load_trajectory(gt_path, "gt")
    ate, trajectory = _trajectory_metrics(gt, est, options)
    report: dict[str, Any] = {
        "estimate": str(est_path), "ground_truth": str(gt_path), "pose_channel": options.pose,
        "reference_poses": len(gt), **trajectory, "warnings": [],
    }
    gt_topics = McapFile(gt_path).topics() if _is_mcap(gt_path) else set()
    metric = T.DEPTH_IMAGE in gt_topics
    warning = scale_warning(options.alignment, ate.alignment.scale, metric)
    if warning:
        report["warnings"].append(warning)
    est_topics = McapFile(est_path).topics() if _is_mcap(est_path) else set()
    if options.pose == "raw" and T.POSE_FINAL in est_topics:
        # the same metrics of the final trajectory, beside the raw poses the map and the objects were made with
        report["final"] = _trajectory_metrics(gt, load_trajectory(est_path, "final"), options)[1]
    conditioning = alignment_conditioning(ate.reference.positions, ate.stats["rmse"], options.alignment)
    if conditioning.ill_conditioned:
        report["alignment_warning"] = conditioning.warning()
    timeline = None
    if T.OBJECT_STATES in est_topics:
        est_objects = read_timeline(est_path, OUTPUT_TOPICS)
        timeline = est_objects.objects
        if T.GT_OBJECTS in gt_topics:
            gt_objects = read_timeline(gt_path, GROUND_TRUTH_TOPICS)
            objects_alignment = object_alignment(options.alignment, ate, metric, conditioning.ill_conditioned)
            m = evaluate_objects(gt_objects, est_objects, objects_alignment, options.match_radius_m,
                                 options.event_window_s)
            report["objects"] = {**asdict(m), "alignment": objects_alignment.kind, "seat_accuracy": m.seat_accuracy,
                                 "seat_free_precision": m.seat_free_precision, "seat_free_recall": m.seat_free_recall}
    if options.recon:
        from scenevggt.errors import InputError

        from .reconstruction import evaluate_reconstruction, gt_cloud_from_recording, map_points_from_output

        if not (_is_mcap(est_path) and _is_mcap(gt_path)):
            raise InputError("--recon needs the output MCAP and the input MCAP (with depth) as --gt")
        recon_alignment = ate.alignment
        if conditioning.ill_conditioned:  # a rotation fitted to noise would misplace the whole map
            recon_alignment = anchor_on_first_pose(ate.reference, ate.estimate, ate.alignment)
        r = evaluate_reconstruction(map_points_from_output(est_path),
                                    gt_cloud_from_recording(gt_path, stride=options.recon_stride,
                                                            gt_voxel_m=options.recon_voxel_m),
                                    recon_alignment, icp=options.icp)
        report["recon_alignment"] = recon_alignment.kind
        report.update({"recon_accuracy": r.accuracy_m, "recon_completion": r.completion_m,
                       "recon_chamfer": r.chamfer_m, "recon_est_points": r.est_points,
                       "recon_gt_points": r.gt_points, "recon_icp_fitness": r.icp_fitness})
    return report, ate, timeline
