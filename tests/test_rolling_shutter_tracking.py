"""The rgbd backend on a rolling-shutter colour camera: told the readout, it tracks as if the shutter were global."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from data_schemas.transforms import rotation_angle
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.rgbd_backend import RGBDBackend
from converters.synthetic.colour_camera import READOUT_S, row_times_s
from scenevggt.testing.toy_scene import ToyRoom, look_at

FPS = 30
FRAMES = 10
BANDS = 16  # rows rendered from one pose: 1.6 ms of readout each, well under a pixel of shear per band
K = CameraIntrinsics(320, 240, 272.0, 272.0, 159.5, 119.5)


def wobbling_pose(t: float) -> np.ndarray:
    """Yawing at 50 deg/s with a 2 Hz swing of +-60 deg/s on top: the turn rate changes by up to 25 deg/s from
    one frame to the next, so the velocity of the frame before is a poor guess of this frame's shear."""
    base = look_at(np.array([0.0, 0.0, -1.2]), np.array([0.0, 0.3, 1.5]))
    a = np.radians(50.0) * t - np.radians(60.0) / (2 * np.pi * 2) * np.cos(2 * np.pi * 2 * t)
    yaw = np.eye(4)
    yaw[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    return base @ yaw


def rolling_shutter_render(room: ToyRoom, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Colour with each band of rows from its own instant; depth with a global shutter at the stamp."""
    rgb, depth = room.render(wobbling_pose(t))
    out = rgb.copy()
    edges = np.linspace(0, K.height, BANDS + 1).astype(int)
    times = row_times_s(K.height)  # the synthetic scene's rolling shutter: the same convention
    for lo, hi in zip(edges[:-1], edges[1:]):
        tau = float(times[(lo + hi - 1) // 2])
        out[lo:hi] = room.render(wobbling_pose(t + tau))[0][lo:hi]
    return out, depth


@pytest.fixture(scope="module")
def renders():
    room = ToyRoom(K)
    return [rolling_shutter_render(room, i / FPS) for i in range(FRAMES)]


def frames(renders, readout_s: float) -> list[Frame]:
    out = []
    for i, (rgb, depth) in enumerate(renders):
        ts = 1_000_000_000 + round(i / FPS * 1e9)
        out.append(Frame(index=i, timestamp_ns=ts, rgb=rgb, intrinsics=K, depth=depth.astype(np.float32),
                         depth_intrinsics=K, depth_timestamp_ns=ts, color_readout_s=readout_s,
                         gt_T_world_camera=wobbling_pose(i / FPS)))
    return out


def errors(config: GeometryConfig, listed: list[Frame]) -> tuple[float, float]:
    """RMS rotation (deg) and translation (m) error of the poses against the truth."""
    pred = RGBDBackend(config).predict(listed)
    G = np.stack([f.gt_T_world_camera for f in listed])
    gt = np.linalg.inv(G[0]) @ G
    est = np.linalg.inv(pred.E_camera_world)
    t_err = np.linalg.norm(est[:, :3, 3] - gt[:, :3, 3], axis=1)
    r_err = np.array([np.degrees(rotation_angle(a[:3, :3].T @ b[:3, :3])) for a, b in zip(est, gt)])
    return float(np.sqrt(np.mean(r_err ** 2))), float(np.sqrt(np.mean(t_err ** 2)))


def test_the_readout_undoes_the_shear(renders):
    r_off, t_off = errors(GeometryConfig(), frames(renders, 0.0))  # the recording does not say
    r_on, t_on = errors(GeometryConfig(), frames(renders, READOUT_S))
    r_cfg, t_cfg = errors(GeometryConfig(rgbd_readout_s=0.0), frames(renders, READOUT_S))
    print(f"rolling shutter: off {r_off:.3f} deg {t_off * 1000:.1f} mm, on {r_on:.3f} deg {t_on * 1000:.1f} mm")
    assert (r_cfg, t_cfg) == (r_off, t_off)  # the config's readout wins: as if the recording did not say
    # measured: off 0.46 deg / 16.0 mm rms, on 0.25 deg / 10.4 mm
    assert t_on < 0.8 * t_off and r_on < 0.7 * r_off, (r_on, t_on, r_off, t_off)


def test_a_frame_whose_motion_changed_is_registered_again(renders):
    listed = frames(renders, READOUT_S)
    r_once, t_once = errors(GeometryConfig(rgbd_shutter_realign_px=0), listed)
    r_again, t_again = errors(GeometryConfig(), listed)
    print(f"motion-model shear only {r_once:.3f} deg {t_once * 1000:.1f} mm, "
          f"re-registered {r_again:.3f} deg {t_again * 1000:.1f} mm")
    # measured: motion model only 0.39 deg / 16.4 mm rms, registered again 0.25 deg / 10.4 mm
    assert t_again < 0.8 * t_once and r_again < 0.8 * r_once, (r_once, t_once, r_again, t_again)
