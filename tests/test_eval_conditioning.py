"""Ill-conditioned trajectory alignments are flagged, and the reconstruction is then anchored on the first pose."""

from __future__ import annotations

import json

import numpy as np
import pytest

from data_schemas.transforms import matrix_to_quat
from scenevggt.cli import main
from scenevggt.eval import compute_ate
from scenevggt.eval.alignment import Alignment
from scenevggt.eval.conditioning import alignment_conditioning, anchor_on_first_pose
from scenevggt.eval.trajectory import Trajectory


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    import cv2

    return cv2.Rodrigues(np.asarray(axis, dtype=np.float64) * angle / np.linalg.norm(axis))[0]


def _trajectory(positions: np.ndarray, rotations: np.ndarray) -> Trajectory:
    return Trajectory(np.arange(len(positions)) * 0.1, positions, np.array([matrix_to_quat(r) for r in rotations]))


def test_a_spread_trajectory_is_well_conditioned():
    rng = np.random.default_rng(0)
    positions = rng.uniform(-1, 1, (50, 3))
    c = alignment_conditioning(positions, residual_rmse_m=0.01, kind="se3")
    assert not c.ill_conditioned and c.warning() is None and c.rotation_uncertainty_rad < 0.05


@pytest.mark.parametrize("positions", [
    np.outer(np.linspace(0, 2, 20), [1.0, 0.5, 0.0]),  # a straight line: rotation about it is free
    np.full((20, 3), 0.3) + np.random.default_rng(1).normal(0, 0.001, (20, 3)),  # 1 mm cluster, 2 mm noise
])
def test_collinear_or_clustered_positions_are_ill_conditioned(positions):
    c = alignment_conditioning(positions, residual_rmse_m=0.002, kind="sim3")
    assert c.ill_conditioned and "ill-conditioned" in c.warning()
    assert not alignment_conditioning(positions, 0.002, "none").ill_conditioned  # nothing fitted


def test_first_pose_anchor_undoes_a_planted_rigid_motion():
    rng = np.random.default_rng(2)
    rotations = np.array([_rot(rng.normal(size=3), 0.3 * rng.random()) for _ in range(8)])
    est = _trajectory(rng.normal(0, 0.002, (8, 3)), rotations)
    R_plant, t_plant = _rot([0.2, 1.0, -0.4], 1.0), np.array([1.0, -2.0, 0.5])  # gt = plant(est)
    ref = est.transformed(R_plant, t_plant)
    fitted = Alignment(_rot([1.0, 0.0, 0.0], 0.7), np.array([0.1, 0.2, 0.3]), 0.8, "sim3")  # a wrong fit
    anchor = anchor_on_first_pose(ref, est.transformed(fitted.R, fitted.t, fitted.scale), fitted)
    np.testing.assert_allclose(anchor.R, R_plant, atol=1e-12)
    np.testing.assert_allclose(anchor.t, t_plant, atol=1e-12)
    points = rng.normal(size=(100, 3))
    np.testing.assert_allclose(anchor.apply(points), points @ R_plant.T + t_plant, atol=1e-12)
    assert anchor.scale == 1.0 and anchor.kind == "first-pose"


def test_umeyama_on_clustered_positions_turns_by_degrees_and_is_flagged():
    """The failure the anchor exists for: millimetre motion with millimetre noise."""
    rng = np.random.default_rng(3)
    rotations = np.array([_rot([0, 1, 0], 0.02 * i) for i in range(10)])
    truth = _trajectory(rng.normal(0, 0.002, (10, 3)), rotations)
    noisy = _trajectory(truth.positions + rng.normal(0, 0.0015, (10, 3)), rotations)
    ate = compute_ate(truth, noisy, "se3", 0.01)
    angle = np.degrees(np.arccos(np.clip((np.trace(ate.alignment.R) - 1) / 2, -1, 1)))
    assert angle > 3  # measured 6.4: the fit turned the estimate although it was never rotated
    assert alignment_conditioning(ate.reference.positions, ate.stats["rmse"], "se3").ill_conditioned


def test_eval_recon_on_ten_7scenes_frames_reports_millimetres(tmp_path, fixtures_dir, capsys):
    rec, out, report = tmp_path / "7s.mcap", tmp_path / "out.mcap", tmp_path / "r.json"
    assert main(["convert", "7scenes", str(fixtures_dir / "sevenscenes_redkitchen_seq01_first10" / "seq-01"),
                 "-o", str(rec)]) == 0
    assert main(["replay", str(rec), "-o", str(out), "--set", "threads=1"]) == 0
    capsys.readouterr()
    assert main(["eval", str(out), "--gt", str(rec), "--recon", "--json", str(report)]) == 0
    text = capsys.readouterr().out
    assert "warning: the trajectory alignment is ill-conditioned" in text
    assert "reconstruction (anchored on the first pose, scale 1)" in text
    r = json.loads(report.read_text())
    assert r["recon_alignment"] == "first-pose" and "ill-conditioned" in r["alignment_warning"]
    assert r["recon_accuracy"] < 0.015  # measured 5.1 mm (was 0.498 m with the fitted rotation)
