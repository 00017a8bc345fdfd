"""The one rotations module (data_schemas.transforms) against scipy's Rotation as the referee."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from data_schemas.transforms import (chordal_mean, matrix_to_quat, pose_matrix, quat_to_matrix,
                                     relative_rotation_angles_deg, rotation_angle, rotation_angles_deg)

TRANSFORMS = "data_schemas/transforms.py"
RNG = np.random.default_rng(3)
ROTATIONS = Rotation.random(200, random_state=4)
# half turns and the identity: the branches of Shepperd's method and the ends of the angle range
SPECIAL = Rotation.from_rotvec(np.vstack([np.pi * np.eye(3), [[0.0, 0.0, 0.0], [0.0, 0.0, 1e-9]]]))


def test_quaternions_match_scipy_in_both_directions():
    for R in (ROTATIONS, SPECIAL):
        for rot in R:
            q = matrix_to_quat(rot.as_matrix())
            ref = rot.as_quat()  # scipy is x, y, z, w too
            assert q[3] >= 0
            np.testing.assert_allclose(np.abs(q @ ref), 1.0, atol=1e-12)  # same rotation (q ~ -q)
            np.testing.assert_allclose(quat_to_matrix(ref), rot.as_matrix(), atol=1e-12)
    # a quaternion of any norm is the rotation it points to
    np.testing.assert_allclose(quat_to_matrix(3.0 * ROTATIONS[0].as_quat()), ROTATIONS[0].as_matrix(), atol=1e-12)


def test_pose_matrix_places_rotation_and_translation():
    T = pose_matrix(np.array([1.0, 2.0, 3.0]), ROTATIONS[1].as_quat())
    np.testing.assert_allclose(T[:3, :3], ROTATIONS[1].as_matrix(), atol=1e-12)
    assert T[:3, 3].tolist() == [1.0, 2.0, 3.0] and T[3].tolist() == [0.0, 0.0, 0.0, 1.0]


@pytest.mark.parametrize("method, atol_deg", [("arccos", 1e-5), ("atan2", 1e-10)])
def test_angles_match_scipy_magnitudes(method, atol_deg):
    expected = np.degrees(ROTATIONS.magnitude())
    np.testing.assert_allclose(rotation_angles_deg(ROTATIONS.as_matrix(), method), expected, atol=atol_deg)
    np.testing.assert_allclose([np.degrees(rotation_angle(R)) for R in ROTATIONS.as_matrix()], expected, atol=1e-5)
    a, b = ROTATIONS[:100], ROTATIONS[100:]
    np.testing.assert_allclose(relative_rotation_angles_deg(a.as_matrix(), b.as_matrix(), method),
                               np.degrees((a.inv() * b).magnitude()), atol=atol_deg)


def test_atan2_is_exactly_zero_for_identical_rotations_and_accurate_near_zero():
    R = ROTATIONS.as_matrix()
    assert (relative_rotation_angles_deg(R, R.copy(), "atan2") == 0.0).all()
    tiny = Rotation.from_rotvec([0.0, 0.0, np.radians(1e-7)]).as_matrix()
    assert rotation_angles_deg(tiny, "atan2") == pytest.approx(1e-7, rel=1e-6)
    assert rotation_angles_deg(tiny, "arccos") == 0.0  # the trace rounds to 3: why the diff uses atan2
    with pytest.raises(ValueError, match="expected 'arccos' or 'atan2'"):
        rotation_angles_deg(tiny, "degrees")


def test_chordal_mean_of_rotations_about_one_axis_is_their_mean_angle():
    angles = np.radians([10.0, 20.0, 40.0])
    R = Rotation.from_rotvec(np.outer(angles, [0.0, 1.0, 0.0])).as_matrix()
    # about one axis the chordal mean is the rotation by the angle whose sine/cosine average points there
    expected = np.arctan2(np.sin(angles).sum(), np.cos(angles).sum())
    mean = chordal_mean(R)
    np.testing.assert_allclose(Rotation.from_matrix(mean).as_rotvec(), [0.0, expected, 0.0], atol=1e-12)
    weighted = chordal_mean(R, np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(weighted, R[0], atol=1e-12)
    noisy = Rotation.from_rotvec(RNG.normal(scale=0.01, size=(50, 3))) * ROTATIONS[5]
    assert np.degrees(rotation_angle(chordal_mean(noisy.as_matrix()).T @ ROTATIONS[5].as_matrix())) < 0.3


def test_rotation_angles_are_computed_only_in_the_rotations_module():
    root = Path(__file__).resolve().parents[1]
    found = [f"{path.relative_to(root)}:{n}" for folder in ("scenevggt", "converters", "recorders", "data_schemas")
             for path in sorted((root / folder).rglob("*.py")) if path.relative_to(root).as_posix() != TRANSFORMS
             for n, line in enumerate(path.read_text().splitlines(), 1)
             if re.search(r"np\.(arccos|arctan2)\(", line)]
    assert found == []
