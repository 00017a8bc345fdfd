"""The world's up direction from hand-held camera poses (semantics/world_up.py)."""

from __future__ import annotations

import numpy as np

from scenevggt.semantics.world_up import WorldUp


def _camera(yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """World-from-camera rotation in a z-up world: camera looks along the heading, pitched down."""
    y, p, r = np.radians([yaw_deg, pitch_deg, roll_deg])
    forward = np.array([np.cos(y) * np.cos(p), np.sin(y) * np.cos(p), -np.sin(p)])
    right = np.array([np.sin(y), -np.cos(y), 0.0])
    down = np.cross(forward, right)
    R = np.stack([right, down, forward], axis=1)  # columns: camera x, y, z in the world
    c, s = np.cos(r), np.sin(r)
    return R @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _angle(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def test_up_survives_a_camera_pitched_down_at_the_chairs():
    """Looking down 25 degrees at chairs while turning over 60 degrees: the mean of the -y axes tilts by the
    pitch; the estimate (orthogonal to the x axes) stays within a degree of up, through small roll."""
    rng = np.random.default_rng(0)
    R = np.stack([_camera(yaw, 25 + rng.normal(0, 3), rng.normal(0, 1.5)) for yaw in np.linspace(-30, 30, 60)])
    up = np.array([0.0, 0.0, 1.0])
    assert _angle(-R[:, :, 1].mean(axis=0), up) > 20  # the old rule's fault
    est = WorldUp()
    for block in np.array_split(R, 6):
        est.add(block)
    assert _angle(est.up(), up) < 1.0


def test_up_before_the_walk_turns_and_with_no_poses():
    """One heading only: pitch cannot be told from the rotations, so the estimate is the mean -y axis;
    with no poses at all it is the camera convention's up (-y)."""
    assert np.allclose(WorldUp().up(), [0.0, -1.0, 0.0])
    est = WorldUp()
    R = np.stack([_camera(0.0, 10.0)] * 10)
    est.add(R)
    assert np.allclose(est.up(), -R[0, :, 1])
