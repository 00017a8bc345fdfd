"""eval: our ATE / RPE equal evo's (the referee, tests only) on real TUM trajectories; TUM I/O; the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from replay_testkit import PLANTED_OFFSET, make_input, replay_to
from scenevggt.cli import main
from scenevggt.eval import compute_ate, compute_rpe, umeyama
from scenevggt.eval.trajectory_io import read_tum, write_tum
from scenevggt.errors import InputError

# (GT, estimate, alignment, max_diff, README: pairs, rmse, mean, max) — fixtures README section 3 (evo 1.38.1)
CASES = [
    ("evo_tum_trajectories/fr2_desk_groundtruth.txt", "evo_tum_trajectories/fr2_desk_ORB.txt", "se3", 0.01,
     2174, 0.008119, 0.007492, 0.024300),
    ("evo_tum_trajectories/fr2_desk_groundtruth.txt", "evo_tum_trajectories/fr2_desk_ORB.txt", "sim3", 0.01,
     2174, 0.006123, 0.005586, 0.021477),
    ("evo_tum_trajectories/fr2_desk_groundtruth.txt", "evo_tum_trajectories/fr2_desk_ORB.txt", "sim3", 0.02,
     2225, 0.006187, None, None),
    ("evo_tum_trajectories/fr2_desk_groundtruth.txt", "evo_tum_trajectories/fr2_desk_ORB_kf_mono.txt", "sim3", 0.01,
     None, 0.007729, 0.007104, 0.015689),
    ("tum_fr1_xyz_lists/groundtruth.txt", "evo_tum_trajectories/freiburg1_xyz-rgbdslam.txt", "se3", 0.01,
     785, 0.013470, 0.012024, 0.034760),
    ("tum_fr1_xyz_lists/groundtruth.txt", "evo_tum_trajectories/freiburg1_xyz-rgbdslam.txt", "none", 0.01,
     785, 0.020079, 0.018063, 0.043289),
    ("tum_fr1_xyz_lists/groundtruth.txt", "evo_tum_trajectories/freiburg1_xyz-ORB_kf_mono.txt", "sim3", 0.01,
     32, 0.009755, 0.008219, 0.027924),
]


def _evo(gt_path, est_path, alignment, max_diff):
    from evo.core import metrics, sync
    from evo.tools import file_interface

    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=max_diff)
    scale = 1.0
    if alignment != "none":
        scale = est.align(ref, correct_scale=alignment == "sim3")[2]
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    rpe = metrics.RPE(metrics.PoseRelation.translation_part, delta=1, delta_unit=metrics.Unit.frames)
    rpe.process_data((ref, est))
    return ape.get_all_statistics(), rpe.get_all_statistics(), ref.num_poses, scale


@pytest.mark.parametrize("gt,est,alignment,max_diff,pairs,rmse,mean,max_", CASES)
def test_ate_and_rpe_equal_evo(fixtures_dir, gt, est, alignment, max_diff, pairs, rmse, mean, max_):
    ours = compute_ate(read_tum(fixtures_dir / gt), read_tum(fixtures_dir / est), alignment, max_diff)
    ours_rpe = compute_rpe(ours.reference, ours.estimate)
    ape, rpe, evo_pairs, evo_scale = _evo(fixtures_dir / gt, fixtures_dir / est, alignment, max_diff)
    assert ours.pairs == evo_pairs
    for key in ("rmse", "mean", "median", "std", "min", "max"):
        assert ours.stats[key] == pytest.approx(ape[key], abs=1e-6)
        assert ours_rpe.stats[key] == pytest.approx(rpe[key], abs=1e-6)
    assert ours.alignment.scale == pytest.approx(evo_scale, abs=1e-6)
    # and the numbers the fixture README prints, to their printed precision
    if pairs is not None:
        assert ours.pairs == pairs
    assert round(ours.stats["rmse"], 6) == rmse
    if mean is not None:
        assert round(ours.stats["mean"], 6) == mean and round(ours.stats["max"], 6) == max_
    if alignment == "sim3" and "ORB.txt" in est and max_diff == 0.01:
        assert round(ours.alignment.scale, 5) == 0.99697


@pytest.mark.parametrize("case", [CASES[0], CASES[1], CASES[4], CASES[5]])
def test_rotation_errors_equal_evo(fixtures_dir, case):
    """ATE rotation RMSE (deg) and RPE rotation (deg per frame) against evo's rotation_angle_deg metrics."""
    from evo.core import metrics, sync
    from evo.tools import file_interface

    gt, est, alignment, max_diff = case[:4]
    ours = compute_ate(read_tum(fixtures_dir / gt), read_tum(fixtures_dir / est), alignment, max_diff)
    ours_rpe = compute_rpe(ours.reference, ours.estimate)
    ref = file_interface.read_tum_trajectory_file(str(fixtures_dir / gt))
    other = file_interface.read_tum_trajectory_file(str(fixtures_dir / est))
    ref, other = sync.associate_trajectories(ref, other, max_diff=max_diff)
    if alignment != "none":
        other.align(ref, correct_scale=alignment == "sim3")
    ape = metrics.APE(metrics.PoseRelation.rotation_angle_deg)
    ape.process_data((ref, other))
    rpe = metrics.RPE(metrics.PoseRelation.rotation_angle_deg, delta=1, delta_unit=metrics.Unit.frames)
    rpe.process_data((ref, other))
    for key in ("rmse", "mean", "median", "max"):
        assert ours.rotation_stats[key] == pytest.approx(ape.get_all_statistics()[key], abs=1e-4)
        assert ours_rpe.rotation_stats[key] == pytest.approx(rpe.get_all_statistics()[key], abs=1e-4)
    assert ours.rotation_stats["rmse"] > 0.1 and ours_rpe.rotation_stats["rmse"] > 0.01  # real, nonzero errors


def test_scale_warning_only_for_sim3_on_metric_input():
    from scenevggt.eval.evaluate import scale_warning

    assert "56%" in scale_warning("sim3", 0.437, metric=True)
    assert scale_warning("sim3", 1.04, metric=True) is None  # within 5 %
    assert scale_warning("sim3", 0.437, metric=False) is None  # monocular: the scale is free
    assert scale_warning("se3", 0.437, metric=True) is None


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(50, 3))
    a = 0.7
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    y = 2.5 * x @ R.T + np.array([1.0, -2.0, 0.5])
    R_, t_, s_ = umeyama(x, y, with_scale=True)
    np.testing.assert_allclose(R_, R, atol=1e-12)
    np.testing.assert_allclose(t_, [1.0, -2.0, 0.5], atol=1e-12)
    assert s_ == pytest.approx(2.5, abs=1e-12)
    assert umeyama(x, y, with_scale=False)[2] == 1.0


def test_tum_round_trip_and_errors(tmp_path, fixtures_dir):
    traj = read_tum(fixtures_dir / "tum_fr1_xyz_lists/groundtruth.txt")
    assert len(traj) == 3000
    out = tmp_path / "t.txt"
    write_tum(out, traj)
    back = read_tum(out)
    np.testing.assert_allclose(back.timestamps, traj.timestamps, atol=1e-9)
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-9)
    np.testing.assert_allclose(back.quats_xyzw, traj.quats_xyzw, atol=1e-9)
    with pytest.raises(Exception, match="already exists"):
        write_tum(out, traj)
    bad = tmp_path / "bad.txt"
    bad.write_text("# header\n1.0 2 3\n")
    with pytest.raises(InputError, match=r"bad.txt:2: expected 'timestamp tx ty tz qx qy qz qw', got"):
        read_tum(bad)


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    d = tmp_path_factory.mktemp("eval")
    rec = make_input(d / "in.mcap", frames=12, with_gt_objects=True)
    out = d / "out.mcap"
    replay_to(rec, out)
    return rec, out, d


def test_eval_cli_on_a_replay(replayed, capsys):
    rec, out, d = replayed
    report, plot = d / "r.json", d / "p.png"
    assert main(["eval", str(out), "--gt", str(rec), "--align", "none", "--json", str(report), "--plot",
                 str(plot)]) == 0
    r = json.loads(report.read_text())
    for key in ("ate_rmse", "ate_mean", "ate_max", "pairs", "alignment", "scale", "rpe_trans_rmse",
                "ate_rot_rmse_deg", "rpe_rot_rmse_deg", "warnings"):
        assert key in r
    offset = float(np.linalg.norm(PLANTED_OFFSET))  # the scripted pipeline's planted error
    assert r["pairs"] == 12 and r["alignment"] == "none"
    assert r["ate_rmse"] == pytest.approx(offset, abs=1e-9) and r["ate_max"] == pytest.approx(offset, abs=1e-9)
    assert r["rpe_trans_rmse"] == pytest.approx(0.0, abs=1e-9)  # a constant offset has no relative error
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    o = r["objects"]
    assert (o["gt_objects"], o["found"], o["missed"], o["hallucinated"], o["id_switches"]) == (3, 3, 0, 0, 0)
    # of the scripted events only one is a scene change (the others are appearances, left-view, ...)
    assert (o["gt_events"], o["events_detected"], o["events_false"], o["seat_accuracy"]) == (1, 1, 0, 1.0)
    # 3 answers, the chair free in the last two: both called free, both found
    assert (o["seat_free_precision"], o["seat_free_called"], o["seat_free_recall"], o["seat_free_gt"]) == (1.0, 2, 1.0, 2)
    assert "free seats: agreement 1.000 (3 GT seats in view); precision 1.000" in capsys.readouterr().out
    # se3 alignment removes the constant offset; TUM text works as the estimate too
    assert main(["eval", str(out), "--gt", str(rec), "--align", "se3", "--json", str(report)]) == 2  # exists
    assert main(["eval", str(out), "--gt", str(rec), "--align", "se3", "--json", str(report), "--force"]) == 0
    assert json.loads(report.read_text())["ate_rmse"] < 1e-9


def test_eval_accepts_tum_text(replayed, tmp_path, fixtures_dir):
    rec, out, _ = replayed
    from scenevggt.eval.trajectory_io import load_trajectory

    est_txt = tmp_path / "est.txt"
    write_tum(est_txt, load_trajectory(out, "raw"))
    gt_txt = tmp_path / "gt.txt"
    write_tum(gt_txt, load_trajectory(rec, "gt"))
    r = tmp_path / "r.json"
    assert main(["eval", str(est_txt), "--gt", str(gt_txt), "--align", "none", "--json", str(r)]) == 0
    assert json.loads(r.read_text())["ate_rmse"] == pytest.approx(np.linalg.norm(PLANTED_OFFSET), abs=1e-6)
    assert main(["eval", str(out), "--gt", str(tmp_path / "missing.mcap")]) == 2


def test_object_metrics_count_misses_hallucinations_and_switches():
    from data_schemas.records import ChangeEvent, ObjectState
    from data_schemas.timeline import ObjectTimeline
    from scenevggt.eval.objects import evaluate_objects

    def o(oid, cls, pos, state="RECENT"):
        return ObjectState(oid, cls, state, 0.9, pos, pos, pos, 0, 0)

    gt = ObjectTimeline(objects=[(10, [o(1, "chair", (0, 0, 0)), o(2, "person", (3, 0, 0))]),
                                  (20, [o(1, "chair", (0, 0, 0)), o(2, "person", (3, 0, 0))])],
                         events=[ChangeEvent(10, 1, "chair", "appeared"), ChangeEvent(20, 2, "person", "removed")])
    est = ObjectTimeline(objects=[(10, [o(7, "chair", (0.1, 0, 0)), o(9, "person", (9, 0, 0))]),
                                   (20, [o(8, "chair", (0.0, 0.2, 0)), o(9, "person", (9, 0, 0))])],
                          events=[ChangeEvent(11, 7, "chair", "appeared"), ChangeEvent(20, 9, "person", "moved")])
    m = evaluate_objects(gt, est, match_radius_m=0.5, event_window_s=1.0)
    # the chair is static: its id changing 7 -> 8 is a switch; the person is never matched (9 m away)
    assert (m.gt_objects, m.found, m.missed, m.hallucinated, m.id_switches) == (2, 1, 1, 1, 1)
    # only scene changes are scored: "appeared" is an observation; the "moved" concerns no matched object
    assert (m.gt_events, m.events_detected, m.events_missed, m.events_false) == (1, 0, 1, 1)


def test_free_seat_precision_counts_phantoms_and_recall_counts_misses():
    from data_schemas.records import ObjectState, SeatAnswer
    from data_schemas.timeline import ObjectTimeline
    from scenevggt.eval.objects import evaluate_objects

    def chair(oid, pos, state="RECENT"):
        return ObjectState(oid, "chair", state, 0.9, pos, pos, pos, 0, 0)

    def seat(sid, status, pos):
        return SeatAnswer(sid, "chair", status, pos)

    # chairs 1 (free) and 2 (occupied) in view; chair 3 (free) remembered, out of view; no chair at x = 9
    gt = ObjectTimeline(objects=[(10, [chair(1, (0, 0, 0)), chair(2, (2, 0, 0)), chair(3, (4, 0, 0), "RETAINED")])],
                         seats=[(10, [seat(1, "free", (0, 0, 0)), seat(2, "occupied", (2, 0, 0)),
                                      seat(3, "free", (4, 0, 0))])])

    def run(*est_seats):
        m = evaluate_objects(gt, ObjectTimeline(seats=[(20, list(est_seats))]), match_radius_m=0.5)
        return m.seat_accuracy, m.seat_free_precision, m.seat_free_recall

    truth = [seat(10, "free", (0.1, 0, 0)), seat(20, "occupied", (2, 0.1, 0)), seat(30, "free", (4, 0, 0))]
    assert run(*truth) == (1.0, 1.0, 1.0)
    # a phantom free seat: agreement cannot see it, precision does
    assert run(*truth, seat(40, "free", (9, 0, 0))) == (1.0, 2 / 3, 1.0)
    # sending someone to the occupied chair hurts agreement and precision; missing the free one, recall
    assert run(seat(10, "unknown", (0, 0, 0)), seat(20, "free", (2, 0, 0)), truth[2]) == (0.0, 0.5, 0.0)
    assert run() == (0.0, None, 0.0)  # no answers: nothing called free, nothing found


def test_changes_are_detected_only_after_they_happen_within_the_window():
    from data_schemas.records import ChangeEvent, ObjectState
    from data_schemas.timeline import ObjectTimeline
    from scenevggt.eval.objects import evaluate_objects

    def o(oid, cls, pos):
        return ObjectState(oid, cls, "RECENT", 0.9, pos, pos, pos, 0, 0)

    s = 1_000_000_000
    gt = ObjectTimeline(objects=[(0, [o(7, "person", (1, 0, 0)), o(9, "backpack", (2, 0, 0))])],
                         events=[ChangeEvent(10 * s, 7, "person", "removed"), ChangeEvent(11 * s, 9, "backpack", "moved")])

    def run(events, window=5.0):
        est = ObjectTimeline(objects=[(0, [o(70, "person", (1, 0, 0)), o(90, "backpack", (2.1, 0, 0))])],
                              events=events)
        m = evaluate_objects(gt, est, event_window_s=window)
        return m.events_detected, m.events_missed, m.events_false

    late_but_in_window = [ChangeEvent(13 * s, 70, "person", "removed"), ChangeEvent(14 * s, 90, "backpack", "removed"),
                          ChangeEvent(14 * s, 90, "backpack", "moved")]
    assert run(late_but_in_window) == (2, 0, 0)  # the bag's removed + moved explain one move
    assert run(late_but_in_window, window=2.0) == (0, 2, 3)
    assert run([ChangeEvent(5 * s, 70, "person", "removed")]) == (0, 2, 1)  # before the change happened
    assert run([ChangeEvent(12 * s, 70, "person", "moved")]) == (0, 2, 0)  # wrong kind, but explained


def test_reconstruction_metrics_on_a_known_offset():
    from scenevggt.eval.alignment import Alignment
    from scenevggt.eval.reconstruction import evaluate_reconstruction

    g = np.stack(np.meshgrid(np.arange(0, 1, 0.02), np.arange(0, 1, 0.02), [0.0]), -1).reshape(-1, 3)
    est = g[::2] + np.array([0.0, 0.0, 0.03])  # half the points, 3 cm off the plane
    r = evaluate_reconstruction(est, g, Alignment.identity(), icp=False)
    assert r.accuracy_m == pytest.approx(0.03, abs=1e-9)
    assert r.completion_m > r.accuracy_m and r.chamfer_m == pytest.approx((r.accuracy_m + r.completion_m) / 2)
    shifted = Alignment(np.eye(3), np.array([0.0, 0.0, -0.03]), 1.0, "se3")  # the trajectory alignment fixes it
    assert evaluate_reconstruction(est, g, shifted, icp=False).accuracy_m == pytest.approx(0.0, abs=1e-9)
    far = evaluate_reconstruction(g + 5.0, g, Alignment.identity(), icp=False)
    assert far.accuracy_m == pytest.approx(0.5)  # distances clipped at 0.5 m


def test_eval_recon_on_a_replay(replayed, tmp_path):
    rec, out, _ = replayed
    r = tmp_path / "r.json"
    # the scripted map points are recorded depth pixels moved by the offset pose; se3 alignment undoes the
    # offset, so with every GT pixel kept (stride 1, no voxel thinning, no ICP) they lie exactly on the GT
    assert main(["eval", str(out), "--gt", str(rec), "--align", "se3", "--recon", "--recon-stride", "1",
                 "--recon-voxel", "0", "--no-icp", "--json", str(r)]) == 0
    data = json.loads(r.read_text())
    assert data["recon_accuracy"] < 1e-5 and data["recon_gt_points"] == 12 * (32 * 24 - 1)
    assert data["recon_completion"] > 0.01  # 60 points cannot cover the GT cloud
    assert data["recon_chamfer"] == pytest.approx((data["recon_accuracy"] + data["recon_completion"]) / 2)
    assert main(["eval", str(out), "--gt", str(rec), "--align", "none", "--recon", "--recon-stride", "1",
                 "--recon-voxel", "0", "--no-icp", "--json", str(r), "--force"]) == 0
    assert json.loads(r.read_text())["recon_accuracy"] == pytest.approx(np.linalg.norm(PLANTED_OFFSET), abs=0.01)


def test_objects_on_metric_input_are_matched_without_a_sim3_scale():
    """A metric estimate (sensor depth) whose trajectory drifts in scale: Sim3 fits a scale of about 0.7 to
    the trajectory, which pulls objects 2.5 m from the path by ~0.7 m, out of the match radius. Objects are
    metric, so on metric input they are matched through the SE3 fit of the same pairs; on non-metric
    input (monocular) the Sim3 scale is the right one and stays."""
    from data_schemas.records import ObjectState
    from scenevggt.eval.ate import compute_ate
    from scenevggt.eval.evaluate import object_alignment
    from data_schemas.timeline import ObjectTimeline
    from scenevggt.eval.objects import evaluate_objects
    from scenevggt.eval.trajectory import Trajectory

    t = np.arange(40) * 0.1
    path = np.stack([np.cos(t), np.sin(t), 0.05 * t], axis=1)  # an arc around the origin, 1 m radius
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    drift = path * (1 + 0.6 * t[:, None] / t[-1])  # the tracker over-estimates motion more and more
    ate = compute_ate(Trajectory(t, path, quats), Trajectory(t, drift, quats), "sim3")
    assert ate.alignment.scale < 0.85  # the fault: Sim3 rescales a metric estimate

    def state(oid, pos):
        return ObjectState(oid, "chair", "RECENT", 1.0, pos, pos, pos, 0, 0)

    chairs = [(2.5, 0.0, 0.0), (0.0, 2.5, 0.0), (-2.5, 0.0, 0.0)]
    gt = ObjectTimeline(objects=[(10, [state(i + 1, p) for i, p in enumerate(chairs)])])
    est = ObjectTimeline(objects=[(10, [state(i + 11, p) for i, p in enumerate(chairs)])])  # metric, right
    assert evaluate_objects(gt, est, ate.alignment).found < 3  # through the Sim3 fit, chairs are lost
    chosen = object_alignment("sim3", ate, metric=True)
    assert chosen.kind == "se3" and chosen.scale == 1.0
    assert evaluate_objects(gt, est, chosen).found == 3
    assert object_alignment("sim3", ate, metric=False) is ate.alignment  # monocular: the scale is free
    assert object_alignment("se3", ate, metric=True) is ate.alignment


def test_objects_of_a_camera_turning_on_the_spot_are_matched_from_its_first_pose():
    """A hand-held camera that stays within a few centimetres: the SE3 fit of the positions determines no
    rotation (ill-conditioned), and the rotation it fits to a 3 cm drift turns objects 3 m away out of the
    match radius. The estimate's world is its first camera's, so objects are matched from the first pose."""
    from data_schemas.records import ObjectState
    from scenevggt.eval.ate import compute_ate
    from scenevggt.eval.conditioning import alignment_conditioning
    from scenevggt.eval.evaluate import object_alignment
    from data_schemas.timeline import ObjectTimeline
    from scenevggt.eval.objects import evaluate_objects
    from scenevggt.eval.trajectory import Trajectory

    t = np.arange(40) * 0.1
    path = np.stack([0.01 * np.cos(3 * t), 0.01 * np.sin(3 * t), 0.002 * t], axis=1)  # 1 cm wobble on the spot
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    drift = path + np.stack([0 * t, 0.03 * t / t[-1], 0 * t], axis=1)  # 3 cm sideways drift, first pose exact
    ate = compute_ate(Trajectory(t, path, quats), Trajectory(t, drift, quats), "se3")
    ill = alignment_conditioning(ate.reference.positions, ate.stats["rmse"], "se3").ill_conditioned
    assert ill

    def state(oid, pos):
        return ObjectState(oid, "chair", "RECENT", 1.0, pos, pos, pos, 0, 0)

    chairs = [(3.0, 0.0, 0.0), (0.0, 3.0, 0.5), (-3.0, 0.0, 0.0), (0.0, -3.0, 0.5)]
    gt = ObjectTimeline(objects=[(10, [state(i + 1, p) for i, p in enumerate(chairs)])])
    est = ObjectTimeline(objects=[(10, [state(i + 11, p) for i, p in enumerate(chairs)])])
    assert evaluate_objects(gt, est, ate.alignment).found < 4  # the fault: a rotation fitted to drift
    chosen = object_alignment("se3", ate, metric=True, ill_conditioned=True)
    assert chosen.kind == "first-pose" and chosen.scale == 1.0
    assert evaluate_objects(gt, est, chosen).found == 4
    assert object_alignment("sim3", ate, metric=True, ill_conditioned=True).kind == "first-pose"
