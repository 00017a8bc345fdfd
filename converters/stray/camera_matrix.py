"""Stray Scanner `camera_matrix.csv`: the last frame's 3x3 K at the capture (video) resolution."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from data_schemas.errors import InputError


def read_camera_matrix(path: Path) -> np.ndarray:
    if not path.is_file():
        raise InputError(f"{path}: missing (a Stray Scanner capture has camera_matrix.csv)")
    rows = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
    if len(rows) != 3:
        raise InputError(f"{path}: {len(rows)} rows, expected 3 (a 3x3 camera matrix)")
    K = np.zeros((3, 3))
    for i, line in enumerate(rows):
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != 3:
            raise InputError(f"{path}: row {i + 1} has {len(cells)} columns, expected 3")
        try:
            K[i] = [float(c) for c in cells]
        except ValueError as exc:
            raise InputError(f"{path}: row {i + 1}: not a number ({exc})") from None
    if not (K[0, 0] > 0 and K[1, 1] > 0) or not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
        raise InputError(f"{path}: not a pinhole camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]: {K.tolist()}")
    return K
