"""A timestamped camera trajectory (camera-to-world), the unit ATE / RPE work on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from data_schemas.transforms import matrix_to_quat, quat_to_matrix


@dataclass
class Trajectory:
    timestamps: np.ndarray  # float64 [N] seconds
    positions: np.ndarray  # float64 [N, 3] metres
    quats_xyzw: np.ndarray  # float64 [N, 4]
    name: str = ""

    def __post_init__(self) -> None:
        self.timestamps = np.asarray(self.timestamps, dtype=np.float64).reshape(-1)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.quats_xyzw = np.asarray(self.quats_xyzw, dtype=np.float64).reshape(-1, 4)
        if not (len(self.timestamps) == len(self.positions) == len(self.quats_xyzw)):
            raise ValueError("trajectory arrays differ in length")

    def __len__(self) -> int:
        return len(self.timestamps)

    @staticmethod
    def from_matrices(timestamps: np.ndarray, poses: np.ndarray, name: str = "") -> "Trajectory":
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        quats = np.array([matrix_to_quat(T[:3, :3]) for T in poses]).reshape(-1, 4)
        return Trajectory(timestamps, poses[:, :3, 3], quats, name)

    def rotations(self) -> np.ndarray:
        return np.array([quat_to_matrix(q) for q in self.quats_xyzw]).reshape(-1, 3, 3)

    def poses(self) -> np.ndarray:
        out = np.tile(np.eye(4), (len(self), 1, 1))
        out[:, :3, :3] = self.rotations()
        out[:, :3, 3] = self.positions
        return out

    def subset(self, indices) -> "Trajectory":
        idx = np.asarray(indices, dtype=np.int64)
        return Trajectory(self.timestamps[idx], self.positions[idx], self.quats_xyzw[idx], self.name)

    def transformed(self, R: np.ndarray, t: np.ndarray, scale: float = 1.0) -> "Trajectory":
        """p' = s R p + t, R' = R R_i (evo's align: scale first, then the rigid transform)."""
        positions = scale * self.positions @ np.asarray(R).T + np.asarray(t)
        rotations = np.einsum("ij,njk->nik", R, self.rotations())
        quats = np.array([matrix_to_quat(r) for r in rotations]).reshape(-1, 4)
        return Trajectory(self.timestamps.copy(), positions, quats, self.name)
