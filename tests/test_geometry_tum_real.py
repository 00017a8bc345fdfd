"""Real hand-held Kinect data: TUM fr1/rpy (first 90 frames) converted and replayed with the defaults.

Three depth images are taken out of the TUM lists, as the sensor drops them in the full sequence (29 of
723): the converter keeps those colour frames colour-only, the replay tracks them and lists them in its
diagnostics. Recorded on this fixture (issue 11): ATE SE3 0.0220 m (the final trajectory, after the pose graph's
later loop closures: 0.0170 m), RPE rotation 0.539 deg/frame with every
odometry level sampled bilinearly (0.0218 m, 0.609 deg with the finest only; 0.0331 m on Open3D's nearest pixel,
repeatable; 0.0325 m, 0.61 deg with depth
registered 1:1, the frames undistorted, the 6 cm jump gate and a block's frames re-anchored after a loop closure
in it (0.0334 m before that; 0.038 m before the gate; 0.031 m, 0.65 deg with the earlier misregistered depth;
0.044 m, 0.55 deg before the keyframe graph); the bounds are about 2-3x that.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from data_schemas import topics as T
from data_schemas.reader import McapFile
from scenevggt.cli import main
from scenevggt.diff import diff_files
from scenevggt.diff.compare import Tolerances
from scenevggt.eval.evaluate import EvalOptions, evaluate

DROPPED = (30, 31, 89)  # depth.txt rows taken out: two in a row, and the very last frame's
# The replay's output, recorded: rewrite it after an intended change with
#   SCENEVGGT_UPDATE_GOLDEN=1 python -m pytest tests/test_geometry_tum_real.py
GOLDEN = Path(__file__).parent / "regression" / "golden" / "tum-fr1-rpy-first90.mcap"


@pytest.fixture(scope="module")
def rpy(tmp_path_factory, fixtures_dir):
    src = fixtures_dir / "tum_fr1_rpy_first90"
    d = tmp_path_factory.mktemp("rpy")
    seq = d / "rgbd_dataset_freiburg1_rpy"
    shutil.copytree(src, seq)
    lines = (seq / "depth.txt").read_text().splitlines(keepends=True)
    header = [line for line in lines if line.startswith("#")]
    rows = [line for line in lines if not line.startswith("#")]
    dropped_stamps = [float(rows[i].split()[0]) for i in DROPPED]
    (seq / "depth.txt").write_text("".join(header + [r for i, r in enumerate(rows) if i not in DROPPED]))
    rec, out = d / "rpy.mcap", d / "out.mcap"
    assert main(["convert", "tum", str(seq), "-o", str(rec)]) == 0
    assert main(["replay", str(rec), "-o", str(out), "--no-progress"]) == 0
    return rec, out, dropped_stamps


def test_defaults_replay_a_converted_tum_folder_with_missing_depth(rpy):
    rec, out, dropped = rpy
    diags = [m.message for m in McapFile(out).messages([T.DIAGNOSTICS])]
    listed = [i for d in diags for i in d["geometry.colour_only_frames"]]
    assert len(listed) == len(DROPPED)
    colour_ns = [m.log_time_ns for m in McapFile(rec).messages([T.COLOR_IMAGE])]
    for i, stamp in zip(listed, dropped):  # the colour frames whose depth was taken out, by their stamps
        assert abs(colour_ns[i] / 1e9 - stamp) < 0.02
    assert diags[-1]["geometry.odometry_failures"] == 0
    poses = [m for m in McapFile(out).messages([T.POSE_RAW])]
    assert len(poses) == 90


def test_ate_on_real_kinect_data(rpy):
    rec, out, _ = rpy
    report, _, _ = evaluate(out, rec, EvalOptions(alignment="se3"))
    assert report["pairs"] == 90
    print(f"fr1/rpy first 90: ATE SE3 {report['ate_rmse']:.4f} m, RPE rotation {report['rpe_rot_rmse_deg']:.3f} deg")
    assert report["ate_rmse"] < 0.09, report["ate_rmse"]
    assert report["rpe_rot_rmse_deg"] < 1.5, report["rpe_rot_rmse_deg"]
    assert np.isfinite(report["ate_rot_rmse_deg"])
    final = report["final"]  # the pose graph's last state: loops closed after a block left move it too
    print(f"fr1/rpy first 90, final trajectory: ATE SE3 {final['ate_rmse']:.4f} m")
    assert final["pairs"] == 90 and final["ate_rmse"] < 0.04, final["ate_rmse"]
    assert final["ate_rmse"] < report["ate_rmse"]  # measured 0.0170 against 0.0220 m


def test_replay_of_real_data_matches_its_recorded_golden(rpy, tmp_path):
    """Every change that moves a pose, the map or a diagnostic-free channel on the real sequence shows here."""
    rec, out, _ = rpy
    if os.environ.get("SCENEVGGT_UPDATE_GOLDEN"):
        shutil.copyfile(out, GOLDEN)
    tolerances = Tolerances(trans_m=1e-5, rot_deg=1e-3)
    report = diff_files(GOLDEN, out, tolerances)
    assert report.ok, report.to_dict()
    # ... and it would catch a changed pipeline: the same recording without rolling-shutter handling
    changed = tmp_path / "changed.mcap"
    assert main(["replay", str(rec), "-o", str(changed), "--no-progress", "--set", "geometry.rgbd_readout_s=0"]) == 0
    assert not diff_files(GOLDEN, changed, tolerances).ok


def test_a_second_replay_in_the_same_process_gives_the_same_poses(rpy, tmp_path):
    """The odometry does not depend on where its buffers land in memory (Open3D's IPP pyramid did: the same
    input gave centimetres apart in one process), so the second run in a warm process repeats the first."""
    rec, out, _ = rpy
    again = tmp_path / "again.mcap"
    assert main(["replay", str(rec), "-o", str(again), "--no-progress"]) == 0
    for topic in (T.POSE_RAW, T.POSE_SMOOTHED):
        first = [m.message for m in McapFile(out).messages([topic])]
        second = [m.message for m in McapFile(again).messages([topic])]
        assert len(first) == len(second) == 90
        assert first == second, topic
