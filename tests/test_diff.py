"""diff: identical outputs pass, planted changes are caught with times, tolerances and alignment apply."""

from __future__ import annotations

import json

import numpy as np
import pytest

from replay_testkit import PLANTED_OFFSET, ScriptedPipeline, make_input, replay_to
from scenevggt.cli import main
from scenevggt.diff import Tolerances, diff_files


class ChangedObjects(ScriptedPipeline):
    """Block 1: the person stays RECENT instead of RETAINED (a planted semantic change)."""

    def _emit(self):
        result = super()._emit()
        if result.block_index == 1:
            for o in result.objects:
                if o.object_id == 2:
                    o.state = "RECENT"
        return result


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("diff")
    rec = make_input(d / "in.mcap", frames=12)
    paths = {}
    for name, pipeline in [("a", ScriptedPipeline(4)), ("same", ScriptedPipeline(4)),
                           ("shifted", ScriptedPipeline(4, offset=PLANTED_OFFSET + np.array([0.05, 0, 0]))),
                           ("objects", ChangedObjects(4))]:
        paths[name] = d / f"{name}.mcap"
        replay_to(rec, paths[name], pipeline=pipeline)
    paths["blocks3"] = d / "blocks3.mcap"
    replay_to(rec, paths["blocks3"], block_size=3, pipeline=ScriptedPipeline(3))
    return paths


def _section(report, prefix):
    return next(s for s in report.sections if s.name.startswith(prefix))


def test_identical_outputs_pass(runs, capsys):
    report = diff_files(runs["a"], runs["same"], chamfer=True)
    assert report.ok and all(s.ok for s in report.sections)
    assert "/scenevggt/diagnostics" in report.ignored_channels
    assert _section(report, "poses /scenevggt/pose/raw").details["max_trans_m"] == 0.0
    assert _section(report, "map points").details["chamfer_m"] == 0.0
    assert report.metadata_differences == []
    assert main(["diff", str(runs["a"]), str(runs["same"])]) == 0
    assert "RESULT: within tolerance" in capsys.readouterr().out


def test_planted_pose_change_is_caught_and_measured(runs, capsys):
    report = diff_files(runs["a"], runs["shifted"])
    assert not report.ok
    poses = _section(report, "poses /scenevggt/pose/raw")
    assert not poses.ok and poses.details["max_trans_m"] == pytest.approx(0.05, abs=1e-9)
    assert poses.details["rms_trans_m"] == pytest.approx(0.05, abs=1e-9)
    assert poses.details["max_rot_deg"] == pytest.approx(0.0, abs=1e-6)
    assert _section(report, "object states").ok  # objects did not change
    assert main(["diff", str(runs["a"]), str(runs["shifted"])]) == 1
    assert "RESULT: DIFFERENT" in capsys.readouterr().out
    # within a loose enough tolerance, or after aligning B onto A, the poses agree
    loose = diff_files(runs["a"], runs["shifted"], Tolerances(trans_m=0.06, points=1.0, instance_pixels=1.0,
                                                               chamfer_m=1.0))
    assert _section(loose, "poses /scenevggt/pose/raw").ok
    aligned = diff_files(runs["a"], runs["shifted"], align="se3")
    assert _section(aligned, "poses /scenevggt/pose/raw").details["max_trans_m"] < 1e-9
    assert main(["diff", str(runs["a"]), str(runs["shifted"]), "--tol-trans", "0.06"]) == 0
    # the map moved with the poses: the Chamfer check catches it
    assert main(["diff", str(runs["a"]), str(runs["shifted"]), "--tol-trans", "0.06", "--chamfer"]) == 1


def test_planted_object_change_is_reported_with_its_time(runs, tmp_path):
    report = diff_files(runs["a"], runs["objects"])
    states = _section(report, "object states")
    assert not states.ok
    diffs = states.details["differences"]
    assert [(d["object_id"], d["kind"], d["detail"]) for d in diffs] == [(2, "state", "RETAINED -> RECENT")]
    from replay_testkit import PERIOD_NS, T0_NS

    assert diffs[0]["time_ns"] == T0_NS + 7 * PERIOD_NS  # block 1's last frame
    assert _section(report, "poses /scenevggt/pose/raw").ok
    out = tmp_path / "r.json"
    assert main(["diff", str(runs["a"]), str(runs["objects"]), "--json", str(out)]) == 1
    data = json.loads(out.read_text())
    assert data["ok"] is False and any(s["name"] == "object states" and not s["ok"] for s in data["sections"])
    assert main(["diff", str(runs["a"]), str(runs["objects"]), "--tol-object-changes", "1"]) == 0


def test_block_size_change_shows_in_metadata_and_counts(runs):
    report = diff_files(runs["a"], runs["blocks3"])
    keys = {k for k, _, _ in report.metadata_differences}
    assert "config.geometry.block_size" in keys
    cloud = _section(report, "map points")
    assert cloud.details["blocks_a"] == 3 and cloud.details["blocks_b"] == 4
    assert _section(report, "poses /scenevggt/pose/raw").ok  # same poses, other block boundaries


def test_diff_of_non_mcap_is_a_user_error(tmp_path, runs, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_text("nope")
    assert main(["diff", str(runs["a"]), str(bad)]) == 2
    assert "not an MCAP" in capsys.readouterr().err


def _obj(object_id: int, state: str = "RECENT", class_name: str = "chair"):
    from data_schemas.records import ObjectState

    return ObjectState(object_id, class_name, state, 0.9, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0, 0)


def test_object_and_seat_presence_changes_are_listed_once_when_they_start():
    from data_schemas.records import SeatAnswer
    from scenevggt.diff.objects import compare_object_states, compare_seats

    a = [(10, [_obj(1), _obj(2)]), (20, [_obj(1), _obj(2)])]
    b = [(10, [_obj(1)]), (20, [_obj(1), _obj(3, "RETAINED", "cup")])]
    got = [(c.time_ns, c.object_id, c.class_name, c.kind, c.detail)
           for c in compare_object_states(a, b, pos_tol_m=0.01, confidence_tol=0.01)]
    assert got == [(10, 2, "chair", "removed", "RECENT"), (20, 3, "cup", "added", "RETAINED")]

    seat_a = [(5, [SeatAnswer(7, "chair", "free", (0.0, 0.0, 0.0))]), (15, [])]
    seat_b = [(5, [SeatAnswer(7, "chair", "occupied", (0.0, 0.0, 0.0)), SeatAnswer(8, "sofa", "free", (1.0, 0.0, 0.0))]),
              (15, [SeatAnswer(8, "sofa", "free", (1.0, 0.0, 0.0))])]
    got = [(c.time_ns, c.object_id, c.class_name, c.kind, c.detail) for c in compare_seats(seat_a, seat_b)]
    assert got == [(5, 8, "sofa", "added", "free"), (5, 7, "chair", "state", "free -> occupied")]


def test_identical_rotated_poses_give_exactly_zero_and_known_angles_are_exact():
    import cv2

    from data_schemas.transforms import rotation_angles_deg
    from scenevggt.diff.poses import compare_poses
    from scenevggt.diff.run_data import Poses

    rng = np.random.default_rng(0)
    mats = np.tile(np.eye(4), (50, 1, 1))
    for T in mats:
        T[:3, :3] = cv2.Rodrigues(rng.normal(size=3))[0]
        T[:3, 3] = rng.normal(size=3)
    poses = Poses(np.arange(50, dtype=np.int64) * 10**8, mats)
    d = compare_poses(poses, Poses(poses.times_ns.copy(), mats.copy()))
    assert (d.max_rot_deg, d.rms_rot_deg, d.max_trans_m) == (0.0, 0.0, 0.0)  # arccos gave ~1e-6 deg here
    for angle in (1e-7, 0.5, 30.0, 179.9):
        R = cv2.Rodrigues(np.array([0.3, -0.8, 0.52]) / np.linalg.norm([0.3, -0.8, 0.52]) * np.radians(angle))[0]
        assert rotation_angles_deg(R, method="atan2") == pytest.approx(angle, rel=1e-9)
