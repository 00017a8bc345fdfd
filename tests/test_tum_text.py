"""The one TUM text reader / writer (converters/tum/lists.py): the converter's ground truth, `scenevggt eval`'s
trajectories and the synthetic TUM folder all go through it."""

from __future__ import annotations

import numpy as np
import pytest

from converters.tum.lists import POSE_DIGITS, read_poses, write_poses
from data_schemas.errors import InputError
from scenevggt.eval.trajectory import Trajectory
from scenevggt.eval.trajectory_io import read_tum, write_tum

GOOD = "1.0 0 0 0 0 0 0 1"


@pytest.mark.parametrize("body, line, problem", [
    ("1.0 1 2 3 0 0 0\n", 3, "expected 'timestamp tx ty tz qx qy qz qw', got '1.0 1 2 3 0 0 0'"),
    ("1.5 1 2 3 0 0 0 1 9\n", 3, "expected 'timestamp tx ty tz qx qy qz qw', got '1.5 1 2 3 0 0 0 1 9'"),
    ("1.5 1 x 3 0 0 0 1\n", 3, "expected numbers after the timestamp"),
    ("1.5 1 nan 3 0 0 0 1\n", 3, "non-finite value"),
    ("1.5 1 2 3 0 0 0 0\n", 3, "quaternion qx qy qz qw has zero length"),
    ("abc 1 2 3 0 0 0 1\n", 3, "timestamp 'abc' is not a number"),
    ("\n# comment\n0.5 1 2 3 0 0 0 1\n", 5, "timestamp 0.5 is earlier than 1.0 on line 2"),
])
def test_parse_errors_name_the_file_and_line(tmp_path, body, line, problem):
    path = tmp_path / "groundtruth.txt"
    path.write_text(f"# timestamp tx ty tz qx qy qz qw\n{GOOD}\n{body}")
    with pytest.raises(InputError) as exc:
        read_poses(path)
    assert str(exc.value).startswith(f"{path}:{line}: ")
    assert problem in str(exc.value)


def test_estimates_may_repeat_stamps_but_the_converter_ground_truth_may_not(tmp_path):
    path = tmp_path / "est.txt"
    path.write_text(f"{GOOD}\n{GOOD}\n0.5,1,2,3,0,0,0,1\n")
    assert read_tum(path).timestamps.tolist() == [1.0, 1.0, 0.5]
    with pytest.raises(InputError, match=r"est.txt:2: duplicate timestamp 1.0 \(also on line 1\)"):
        read_poses(path)


def test_round_trip_keeps_nine_decimals_and_exact_stamps(tmp_path):
    rng = np.random.default_rng(3)
    positions = rng.uniform(-50, 50, (40, 3))
    quats = rng.normal(size=(40, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    stamps = [f"1700000000.{i:06d}" for i in range(40)]
    path = tmp_path / "t.txt"
    write_poses(path, stamps, positions, quats)
    back = read_poses(path)
    assert back.stamp_texts == stamps and back.stamps_ns == [1_700_000_000_000_000_000 + 1000 * i for i in range(40)]
    assert np.max(np.abs(back.values[:, :3] - positions)) <= 0.5 * 10.0 ** -POSE_DIGITS + 1e-12
    assert np.max(np.abs(back.values[:, 3:] - quats)) <= 0.5 * 10.0 ** -POSE_DIGITS + 1e-15
    assert path.read_text().splitlines()[0] == "# timestamp tx ty tz qx qy qz qw"
    # eval's writer is the same writer: float stamps get the same nine decimals
    traj = Trajectory(np.array([0.1, 0.2]), positions[:2], quats[:2])
    write_tum(tmp_path / "e.txt", traj)
    assert (tmp_path / "e.txt").read_text().splitlines()[1].split()[0] == "0.100000000"
    with pytest.raises(Exception, match="already exists"):
        write_poses(path, stamps, positions, quats)


def test_synthetic_tum_ground_truth_is_written_by_the_same_writer(tmp_path):
    from converters.synthetic import SynthConfig, generate_synthetic_tum, iter_synthetic_frames
    from converters.synthetic.write_tum import tum_stamp

    config = SynthConfig(frames=3, width=32, height=24)
    generate_synthetic_tum(tmp_path / "seq", config)
    poses = read_poses(tmp_path / "seq" / "groundtruth.txt")
    frames = list(iter_synthetic_frames(config))
    assert poses.stamp_texts == [tum_stamp(f.timestamp_ns) for f in frames]
    assert poses.header[2] == "timestamp tx ty tz qx qy qz qw"
    assert all(len(v.split(".")[1]) == POSE_DIGITS
               for v in (tmp_path / "seq" / "groundtruth.txt").read_text().splitlines()[3].split()[1:])
    for frame, row in zip(frames, poses.values):
        assert np.max(np.abs(row[:3] - frame.T_world_camera[:3, 3])) <= 1e-9
