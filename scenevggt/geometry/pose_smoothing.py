"""CCMA on a camera trajectory: centres by CCMA, rotations by a Hann-weighted chordal mean over the
same moving-average window, so position and orientation are smoothed consistently."""

from __future__ import annotations

import numpy as np

from data_schemas.transforms import chordal_mean

from .ccma import ccma, kernel, ma_half_widths


def smooth_poses(T_world_camera: np.ndarray, w_ma: int = 5, w_cc: int = 3, mode: str = "fill_boundary",
                 kind: str = "hanning", rotations: str = "chordal") -> np.ndarray:
    """Smoothed copies of camera-to-world poses [N,4,4] (N < 3: unchanged).

    mode "none" leaves the points the filter cannot reach raw; rotations "none" keeps them raw.
    """
    T = np.asarray(T_world_camera, dtype=np.float64)
    n = len(T)
    out = T.copy()
    if n < 3:
        return out
    centres = T[:, :3, 3]
    reach = w_ma + w_cc + 1
    if mode == "none":
        if n >= 2 * reach + 1:
            out[reach:n - reach, :3, 3] = ccma(centres, w_ma, w_cc, "none", kind)
        valid = np.zeros(n, bool)
        valid[reach:n - reach] = True
    else:
        out[:, :3, 3] = ccma(centres, w_ma, w_cc, mode, kind)
        valid = np.ones(n, bool)
    if rotations == "none":
        return out
    widths = ma_half_widths(n, w_ma, w_cc, mode)
    R = T[:, :3, :3]
    for i in range(n):
        h = int(widths[i])
        if not valid[i] or h == 0:
            continue
        idx = np.clip(np.arange(i - h, i + h + 1), 0, n - 1)  # padding: repeat the end rotations
        out[i, :3, :3] = chordal_mean(R[idx], kernel(h, kind))
    return out
