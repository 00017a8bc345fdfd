"""Which colour/depth intrinsics a TUM-style folder gets, and why (said loudly: a wrong guess is silent harm).

Order: `--calibration FILE` (OpenCV / ROS YAML, read as `record` reads it), then `--intrinsics
fx,fy,cx,cy[,w,h]`, then `--camera`, then the fr1/fr2/fr3 named by the sequence, then the ROS default.
The depth gets the colour camera's intrinsics, distortion included: TUM's depth images are registered to the
colour image pixel for pixel (OpenNI's registration), and so is a user-given camera's depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from data_schemas.records import CameraIntrinsics
from data_schemas.errors import InputError

from .cameras import COLOR_CAMERAS, ROS_DEFAULT, camera_from_name


@dataclass(frozen=True)
class IntrinsicsChoice:
    color: CameraIntrinsics  # width/height 0 = adopt the images' size
    depth: CameraIntrinsics
    camera_model: str  # recording metadata: tum_fr1 | tum_ros | user_intrinsics | calibration_file
    reason: str

    def announcement(self) -> str:
        c = self.color
        size = f"{c.width}x{c.height}" if c.width else "the images' size"
        return (f"intrinsics: fx={c.fx:g} fy={c.fy:g} cx={c.cx:g} cy={c.cy:g} for {size} — {self.reason}")


def parse_intrinsics_spec(spec: str) -> CameraIntrinsics:
    """`fx,fy,cx,cy` or `fx,fy,cx,cy,width,height` -> pinhole intrinsics without distortion."""
    parts = [p.strip() for p in spec.split(",")]
    if len(parts) not in (4, 6):
        raise InputError(f"--intrinsics {spec!r}: expected fx,fy,cx,cy or fx,fy,cx,cy,width,height")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--intrinsics {spec!r}: expected numbers, e.g. 615.2,615.4,320.1,240.3") from None
    if not all(math.isfinite(v) for v in values) or values[0] <= 0 or values[1] <= 0:
        raise InputError(f"--intrinsics {spec!r}: focal lengths must be positive and every value finite")
    width = height = 0
    if len(values) == 6:
        if not (values[4] == int(values[4]) > 0 and values[5] == int(values[5]) > 0):
            raise InputError(f"--intrinsics {spec!r}: width and height must be positive whole numbers")
        width, height = int(values[4]), int(values[5])
    fx, fy, cx, cy = values[:4]
    return CameraIntrinsics(width, height, fx, fy, cx, cy, "plumb_bob", (0.0,) * 5)


def _from_calibration(path: Path) -> CameraIntrinsics:
    from recorders.calibration import load_calibration_file

    calib = load_calibration_file(path)
    K = calib.K
    return CameraIntrinsics(calib.width or 0, calib.height or 0, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]),
                            float(K[1, 2]), calib.distortion_model, calib.distortion)


def choose_intrinsics(*, calibration: Path | None, intrinsics: str | None, camera: str | None,
                      names: tuple[str, ...]) -> IntrinsicsChoice:
    """Pick the intrinsics by the documented order; `names` are the sequence / folder names to read fr1/2/3 from."""
    given = [flag for flag, v in (("--calibration", calibration), ("--intrinsics", intrinsics),
                                  ("--camera", camera)) if v is not None]
    if len(given) > 1:
        raise InputError(f"{' and '.join(given)} both choose the intrinsics: give only one")
    if calibration is not None:
        intr = _from_calibration(Path(calibration))
        return IntrinsicsChoice(intr, intr, "calibration_file", f"from the calibration file {calibration}")
    if intrinsics is not None:
        intr = parse_intrinsics_spec(intrinsics)
        return IntrinsicsChoice(intr, intr, "user_intrinsics", "from --intrinsics")
    if camera is not None:
        return IntrinsicsChoice(COLOR_CAMERAS[camera], COLOR_CAMERAS[camera], f"tum_{camera}",
                                f"TUM {camera} calibration, chosen with --camera")
    named = camera_from_name(*names)
    shown = next((n for n in names if n), "")
    if named is not None:
        return IntrinsicsChoice(COLOR_CAMERAS[named], COLOR_CAMERAS[named], f"tum_{named}",
                                f"TUM {named} calibration, because the name {shown!r} says {named}; if this is "
                                f"another camera pass --intrinsics fx,fy,cx,cy or --calibration FILE")
    return IntrinsicsChoice(ROS_DEFAULT, ROS_DEFAULT, "tum_ros",
                            f"the ROS default (a guess: the name {shown!r} says no fr1/fr2/fr3); for your own camera "
                            f"pass --intrinsics fx,fy,cx,cy or --calibration FILE")
