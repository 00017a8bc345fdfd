"""Camera calibration for a recording: from the device, from a calibration file, or a documented guess.

Files (format detected from the content):
- OpenCV FileStorage (YAML `%YAML:1.0` with `!!opencv-matrix`, or XML / JSON): `camera_matrix` (3x3),
  `distortion_coefficients` (1xN / Nx1), optional `image_width` / `image_height`;
- ROS `camera_info` YAML (camera_calibration's output): `image_width`, `image_height`,
  `camera_matrix: {rows: 3, cols: 3, data: [...]}`, `distortion_model`, `distortion_coefficients: {data}`.
A file made for another resolution of the same aspect ratio is rescaled (noted); any other size mismatch
is an error, raised before recording starts.

No calibration at all: `guess_intrinsics` — fx = fy = image width (a 53 degree horizontal field of view,
typical of webcams), principal point at the image centre, no distortion. The session's metadata marks it
as guessed (camera_model "guessed_pinhole"), because poses and depth scales computed with it are rough.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from data_schemas.records import CameraIntrinsics

from .errors import CalibrationError

GUESSED_MODEL = "guessed_pinhole"
_DISTORTION_LENGTHS = (0, 4, 5, 8, 12, 14)


@dataclass(frozen=True)
class Calibration:
    intrinsics: CameraIntrinsics
    source: str  # "device", "file", "guessed"
    camera_model: str  # value for the recording metadata's camera_model key
    note: str = ""


def guess_intrinsics(width: int, height: int) -> CameraIntrinsics:
    f = float(width)
    return CameraIntrinsics(int(width), int(height), f, f, (width - 1) / 2.0, (height - 1) / 2.0)


def guessed(width: int, height: int) -> Calibration:
    return Calibration(guess_intrinsics(width, height), "guessed", GUESSED_MODEL,
                       "no calibration given: pinhole guess fx=fy=width, centred principal point, no distortion")


@dataclass(frozen=True)
class CalibrationFile:
    """What a calibration file says, before it is fitted to the stream's image size."""

    path: Path
    fmt: str  # "opencv" or "ros"
    K: np.ndarray
    distortion: tuple[float, ...]
    distortion_model: str
    width: int | None
    height: int | None

    def fit(self, width: int, height: int) -> Calibration:
        """Intrinsics for the image size actually recorded."""
        fw, fh = self.width or width, self.height or height
        intr = CameraIntrinsics(fw, fh, float(self.K[0, 0]), float(self.K[1, 1]), float(self.K[0, 2]),
                                float(self.K[1, 2]), self.distortion_model, self.distortion)
        note = ""
        if (fw, fh) != (width, height):
            if abs(fw * height - fh * width) > max(fw, fh) // 100:
                raise CalibrationError(f"{self.path}: calibration is for {fw}x{fh} images but the source delivers "
                                       f"{width}x{height} (different aspect ratio: recalibrate at this size)")
            intr = intr.scaled(width, height)
            note = f"calibration rescaled from {fw}x{fh} to {width}x{height}"
        return Calibration(intr, "file", "user", note)


def _check_K(path: Path, K: np.ndarray) -> np.ndarray:
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3):
        raise CalibrationError(f"{path}: camera_matrix must be 3x3, got shape {K.shape}")
    if not np.all(np.isfinite(K)):
        raise CalibrationError(f"{path}: camera_matrix has non-finite values")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise CalibrationError(f"{path}: camera_matrix needs positive focal lengths, got fx={K[0, 0]} fy={K[1, 1]}")
    if abs(K[2, 2] - 1.0) > 1e-9 or abs(K[2, 0]) > 1e-9 or abs(K[2, 1]) > 1e-9 or abs(K[1, 0]) > 1e-9:
        raise CalibrationError(f"{path}: camera_matrix is not a pinhole matrix (last row must be 0 0 1)")
    return K


def _check_distortion(path: Path, values) -> tuple[float, ...]:
    d = tuple(float(v) for v in np.asarray(values if values is not None else [], dtype=np.float64).ravel())
    if len(d) not in _DISTORTION_LENGTHS:
        raise CalibrationError(f"{path}: distortion_coefficients has {len(d)} values (expected one of "
                               f"{', '.join(map(str, _DISTORTION_LENGTHS))})")
    if not all(math.isfinite(v) for v in d):
        raise CalibrationError(f"{path}: distortion_coefficients has non-finite values")
    return d or (0.0,) * 5


def _size(path: Path, w, h) -> tuple[int | None, int | None]:
    if w is None and h is None:
        return None, None
    try:
        w, h = int(w), int(h)
    except (TypeError, ValueError):
        raise CalibrationError(f"{path}: image_width / image_height must both be integers") from None
    if w <= 0 or h <= 0:
        raise CalibrationError(f"{path}: image size {w}x{h} is not positive")
    return w, h


def _load_opencv(path: Path) -> CalibrationFile:
    import cv2

    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parser errors surface as either
        detail = str(getattr(exc, "__cause__", None) or exc).strip().splitlines()[-1]
        raise CalibrationError(f"{path}: not a readable OpenCV calibration file ({detail})") from None
    try:
        if not fs.isOpened():
            raise CalibrationError(f"{path}: not a readable OpenCV calibration file")
        node = fs.getNode("camera_matrix")
        if node.empty():
            raise CalibrationError(f"{path}: OpenCV calibration file has no camera_matrix")
        K = node.mat()
        if K is None:
            raise CalibrationError(f"{path}: camera_matrix is not an opencv-matrix")
        dnode = fs.getNode("distortion_coefficients")
        dist = None if dnode.empty() else dnode.mat()
        wn, hn = fs.getNode("image_width"), fs.getNode("image_height")
        w = None if wn.empty() else wn.real()
        h = None if hn.empty() else hn.real()
    except (cv2.error, SystemError) as exc:  # a node of the wrong kind (a sequence, a tag OpenCV does not know)
        detail = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise CalibrationError(f"{path}: not a readable OpenCV calibration file ({detail})") from None
    finally:
        fs.release()
    return CalibrationFile(path, "opencv", _check_K(path, K), _check_distortion(path, dist), "plumb_bob",
                           *_size(path, w, h))


def _matrix_field(path: Path, doc: dict, key: str, required: bool) -> np.ndarray | None:
    value = doc.get(key)
    if value is None:
        if required:
            raise CalibrationError(f"{path}: ROS camera_info has no {key}")
        return None
    if not isinstance(value, dict) or "data" not in value:
        raise CalibrationError(f"{path}: {key} must be a mapping with rows, cols and data")
    try:
        data = np.asarray(value["data"], dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(f"{path}: {key}.data is not a list of numbers") from None
    rows, cols = value.get("rows"), value.get("cols")
    if rows is not None and cols is not None:
        if int(rows) * int(cols) != data.size:
            raise CalibrationError(f"{path}: {key} says {rows}x{cols} but has {data.size} values")
        data = data.reshape(int(rows), int(cols))
    return data


def _load_ros(path: Path, doc: dict) -> CalibrationFile:
    K = _matrix_field(path, doc, "camera_matrix", True)
    if K.size != 9:
        raise CalibrationError(f"{path}: camera_matrix must have 9 values, got {K.size}")
    dist = _matrix_field(path, doc, "distortion_coefficients", False)
    model = str(doc.get("distortion_model") or "plumb_bob")
    if "image_width" not in doc or "image_height" not in doc:
        raise CalibrationError(f"{path}: ROS camera_info needs image_width and image_height")
    return CalibrationFile(path, "ros", _check_K(path, K.reshape(3, 3)), _check_distortion(path, dist), model,
                           *_size(path, doc.get("image_width"), doc.get("image_height")))


def load_calibration_file(path: str | os.PathLike) -> CalibrationFile:
    """Parse and check a calibration file; every problem is a CalibrationError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: no such calibration file")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot read calibration file ({exc.strerror})") from None
    head = text.lstrip()[:200]
    if head.startswith("%YAML:1") or "!!opencv-matrix" in text or head.startswith("<?xml") or \
            path.suffix.lower() in (".xml", ".json"):
        return _load_opencv(path)
    import yaml

    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CalibrationError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise CalibrationError(f"{path}: expected an OpenCV or ROS camera calibration (a YAML mapping)")
    if isinstance(doc.get("camera_matrix"), dict):
        return _load_ros(path, doc)
    raise CalibrationError(f"{path}: no camera_matrix found (expected an OpenCV FileStorage file or a ROS "
                           f"camera_info YAML)")
