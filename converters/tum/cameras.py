"""Calibrated TUM RGB-D cameras (640x480), from the dataset's calibration page.

Colour: per-Kinect calibration with plumb_bob distortion (k1 k2 p1 p2 k3); fr3's images are already
undistorted. Depth: the tgz depth images are registered to the colour image pixel for pixel (OpenNI's
registration: TUM documents a 1:1 correspondence), so they carry the colour camera's intrinsics, distortion
included. Measured on fr1/rpy (`tests/test_tum_depth_registration.py`): depth edges fall on colour edges to
within 4 px when paired 1:1, and 16 px off when the depth is instead resampled from the ROS default
intrinsics (525, 319.5, 239.5) to the colour camera's, as TUM's advice for point clouds from depth alone
would suggest.
"""

from __future__ import annotations

import re

from data_schemas.records import CameraIntrinsics

WIDTH, HEIGHT = 640, 480

ROS_DEFAULT = CameraIntrinsics(WIDTH, HEIGHT, 525.0, 525.0, 319.5, 239.5, "plumb_bob", (0.0, 0.0, 0.0, 0.0, 0.0))

COLOR_CAMERAS: dict[str, CameraIntrinsics] = {
    "fr1": CameraIntrinsics(WIDTH, HEIGHT, 517.3, 516.5, 318.6, 255.3, "plumb_bob",
                            (0.2624, -0.9531, -0.0054, 0.0026, 1.1633)),
    "fr2": CameraIntrinsics(WIDTH, HEIGHT, 520.9, 521.0, 325.1, 249.7, "plumb_bob",
                            (0.2312, -0.7849, -0.0033, -0.0001, 0.9172)),
    "fr3": CameraIntrinsics(WIDTH, HEIGHT, 535.4, 539.2, 320.1, 247.6, "plumb_bob", (0.0, 0.0, 0.0, 0.0, 0.0)),
    "ros": ROS_DEFAULT,
}

CAMERA_CHOICES = tuple(COLOR_CAMERAS)

#: Rolling-shutter readout of the colour camera (first row to last, seconds) recorded for the TUM sets. The
#: dataset does not publish it; it is estimated on fr1/rpy, the sequence with the fastest turns, as the readout
#: that tracks best. Tracker alone, ATE SE3 mm started at frames 0/2/4/6/9 (mean): 0 ms 27.5/28.6/27.7/26.8/32.8
#: (28.7), 20 ms 25.3/24.1/25.0/25.5/27.8 (25.5), 25 ms 26.6/26.6/27.1/25.7/26.3 (26.5); at 0/4/9: 33 ms
#: 28.6/27.5/27.5, 15 ms 25.0/24.5/37.6, 10 ms 33.0/41.2/45.4 (runs this chaotic move by 1-2 mm on any change).
#: Re-checked once depth was registered 1:1 and the frames undistorted: 20 ms 28.1/23.5/25.6/26.0 from frames
#: 0/2/4/9, 25 ms 23.9 (0), 28.6 (4), 59.2 (9), 30 ms 29.7 (0), 28.7 (4): 20 ms stays.
TUM_READOUT_S = 0.020
TUM_KINECTS = ("fr1", "fr2", "fr3")  # the sets it is recorded for; a guessed camera ("ros") gets 0: not known

_FREIBURG = re.compile(r"(?:freiburg|fr)([123])(?![0-9])")


def camera_from_name(*names: str | None) -> str | None:
    """'rgbd_dataset_freiburg1_xyz' / 'fr2_desk' -> 'fr1' / 'fr2'; None when no name says."""
    for name in names:
        if not name:
            continue
        match = _FREIBURG.search(name.lower())
        if match:
            return f"fr{match.group(1)}"
    return None
