"""Stray Scanner LiDAR depth (`depth/NNNNNN.png|npy`, uint16 mm) and confidence (`confidence/NNNNNN.png`).

- Since 2022-02-15: 16-bit grey PNG, millimetres (round(depth_m * 1000)), 256x192, 0 = no data.
- 2021-02-27 .. 2022-02-15: `.npy`, uint16 millimetres, shape (192, 256).
- Before 2021-02-27 (pre-release builds): depth packed into 8-bit RGB PNGs by a buggy encoder: not read.
A frame whose ARFrame had no sceneDepth has no file; that frame simply has no depth.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from data_schemas.errors import InputError

PNG16 = "png16"
NPY = "npy"
PACKED_RGB = "packed-rgb-png"
NONE = "none"


def depth_kind(folder: Path) -> str:
    """Which depth layout a capture's `depth/` folder holds (checked on its first file)."""
    if not folder.is_dir():
        return NONE
    npy = sorted(folder.glob("*.npy"))
    png = sorted(folder.glob("*.png"))
    if npy:
        return NPY
    if not png:
        return NONE
    img = cv2.imread(str(png[0]), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{png[0]}: not a readable PNG")
    if img.dtype == np.uint16 and img.ndim == 2:
        return PNG16
    if img.dtype == np.uint8 and img.ndim == 3:
        return PACKED_RGB
    raise InputError(f"{png[0]}: depth PNG is {img.dtype} with shape {img.shape}; expected 16-bit grey (millimetres)")


def read_depth_mm(folder: Path, frame: str, kind: str) -> np.ndarray | None:
    """uint16 millimetres (H, W), or None when the frame has no depth file."""
    if kind == NPY:
        path = folder / f"{frame}.npy"
        if not path.is_file():
            return None
        try:
            depth = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise InputError(f"{path}: not a readable .npy array ({exc})") from None
    elif kind == PNG16:
        path = folder / f"{frame}.png"
        depth = _read_png(path)
        if depth is None:
            return None
    else:
        return None
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise InputError(f"{path}: depth is {depth.dtype} with shape {depth.shape}; expected 2-D uint16 millimetres")
    return depth


def read_confidence(folder: Path, frame: str) -> np.ndarray | None:
    path = folder / f"{frame}.png"
    conf = _read_png(path)
    if conf is None:
        return None
    if conf.dtype != np.uint8 or conf.ndim != 2:
        raise InputError(f"{path}: confidence is {conf.dtype} with shape {conf.shape}; expected 2-D uint8 (0, 1, 2)")
    if conf.size and int(conf.max()) > 2:
        raise InputError(f"{path}: confidence values up to {int(conf.max())}; ARKit confidence is 0, 1 or 2")
    return conf


def _read_png(path: Path) -> np.ndarray | None:
    """The PNG as stored (no conversion), None when the frame has no such file; a corrupt file is an error."""
    if not path.is_file():
        return None
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{path}: not a readable PNG (corrupt file)")
    return img
