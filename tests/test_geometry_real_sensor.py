"""The rgbd backend on real-sensor faults: depth captured at its own instant, colour frames without depth."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.depth_timing import depth_at_colour_time
from scenevggt.geometry.motion_model import Velocity
from scenevggt.geometry.rgbd_backend import RGBDBackend
from data_schemas.transforms import rotation_angle
from scenevggt.testing.toy_scene import ToyRoom, look_at

FPS = 30
DEPTH_LAG_S = 0.015  # a Kinect-like offset of depth after colour
# Per-frame lags as a Kinect's free-running depth clock gives them (0-20 ms): a constant lag would cancel
# in relative poses under constant velocity; a varying one does not.
LAGS_S = (0.0, 0.018, 0.004, 0.015, 0.009, 0.020, 0.002, 0.012, 0.017, 0.006, 0.019, 0.001)
K = CameraIntrinsics(320, 240, 272.0, 272.0, 159.5, 119.5)


def turning_pose(t: float) -> np.ndarray:
    """A camera in the toy room yawing at 60 deg/s while sliding sideways at 0.3 m/s."""
    base = look_at(np.array([0.0, 0.0, -1.2]), np.array([0.0, 0.3, 1.5]))
    a = np.radians(60.0) * t
    yaw = np.eye(4)
    yaw[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T = base @ yaw
    T[:3, 3] += [0.3 * t, 0.0, 0.0]
    return T


@pytest.fixture(scope="module")
def lagged_frames():
    room = ToyRoom(K)
    frames = []
    for i, lag in enumerate(LAGS_S):
        t = i / FPS
        rgb, _ = room.render(turning_pose(t))
        _, depth = room.render(turning_pose(t + lag))
        ts = 1_000_000_000 + round(t * 1e9)
        frames.append(Frame(index=i, timestamp_ns=ts, rgb=rgb, intrinsics=K, depth=depth.astype(np.float32),
                            depth_intrinsics=K, depth_timestamp_ns=ts + round(lag * 1e9),
                            gt_T_world_camera=turning_pose(t)))
    return frames


def errors(pred, frames):
    G = np.stack([f.gt_T_world_camera for f in frames])
    gt = np.linalg.inv(G[0]) @ G
    est = np.linalg.inv(pred.E_camera_world)
    t_err = np.linalg.norm(est[:, :3, 3] - gt[:, :3, 3], axis=1)
    r_err = np.array([np.degrees(rotation_angle(a[:3, :3].T @ b[:3, :3])) for a, b in zip(est, gt)])
    return t_err, r_err


def test_motion_model_round_trip():
    T_a = turning_pose(0.0)
    T_b = turning_pose(0.05)
    v = Velocity.between(T_a, T_b, 0.05)
    np.testing.assert_allclose(T_a @ v.motion_over(0.05), T_b, atol=1e-4)  # yaw + slide: nearly constant twist
    np.testing.assert_array_equal(v.motion_over(0.0), np.eye(4))
    np.testing.assert_allclose(v.motion_over(0.02) @ v.motion_over(0.03), v.motion_over(0.05), atol=5e-4)
    assert np.degrees(np.linalg.norm(v.angular)) == pytest.approx(60.0, rel=1e-6)


def test_depth_moved_to_the_colour_instant_matches_a_render_there():
    room = ToyRoom(K)
    _, at_colour = room.render(turning_pose(0.0))
    _, at_depth = room.render(turning_pose(DEPTH_LAG_S))
    T_colour_depth = np.linalg.inv(turning_pose(0.0)) @ turning_pose(DEPTH_LAG_S)
    moved = depth_at_colour_time(at_depth, K, T_colour_depth)
    both = np.isfinite(moved) & np.isfinite(at_colour)
    assert both.mean() > 0.9
    before = np.abs(at_depth - at_colour)[both]
    after = np.abs(moved - at_colour)[both]
    assert np.median(after) < 0.003 and np.median(before) > 5 * np.median(after)
    assert depth_at_colour_time(at_depth, K, np.eye(4)) is at_depth  # coinciding stamps: untouched


def test_depth_time_compensation_removes_the_lag_bias(lagged_frames):
    on = RGBDBackend(GeometryConfig()).predict(lagged_frames)
    off = RGBDBackend(GeometryConfig(rgbd_depth_time=False)).predict(lagged_frames)
    t_on, r_on = errors(on, lagged_frames)
    t_off, r_off = errors(off, lagged_frames)
    # measured: on 0.17 deg / 10 mm max (0.07 deg rms), off 0.60 deg / 35 mm max (0.41 deg rms)
    assert r_on.max() < 0.4 and t_on.max() < 0.025, (r_on, t_on)
    assert np.sqrt(np.mean(r_on ** 2)) < 0.4 * np.sqrt(np.mean(r_off ** 2)), (r_on, r_off)
    assert np.sqrt(np.mean(t_on ** 2)) < 0.5 * np.sqrt(np.mean(t_off ** 2)), (t_on, t_off)


def test_colour_only_frames_are_tracked_and_listed(lagged_frames):
    frames = list(lagged_frames[:8])
    for i in (3, 7):  # one inside the list, the last one (no later depth frame to lean on)
        f = frames[i]
        frames[i] = Frame(index=f.index, timestamp_ns=f.timestamp_ns, rgb=f.rgb, intrinsics=f.intrinsics,
                          gt_T_world_camera=f.gt_T_world_camera)
    backend = RGBDBackend(GeometryConfig())
    pred = backend.predict(frames)
    assert backend.colour_only_frames == [3, 7] and backend.failures == 0
    assert np.isnan(pred.depth[3]).all() and (pred.depth_conf[3] == 1.0).all()  # nothing for the map
    t_err, r_err = errors(pred, frames)
    assert r_err.max() < 0.5 and t_err.max() < 0.015, (r_err, t_err)


class _Source:
    """What the replay's pre-flight check reads of a FrameSource."""

    def __init__(self, colour_ns, depth_for):
        self.color_ns, self.depth_for, self.depth_max_dt_ns = np.array(colour_ns), depth_for, 20_000_000

    def __len__(self):
        return len(self.color_ns)


def test_rgbd_without_any_depth_is_refused_before_the_run(capsys):
    from pathlib import Path

    from scenevggt.config import PipelineConfig
    from scenevggt.errors import InputError
    from scenevggt.replay.runner import check_backend_inputs

    with pytest.raises(InputError, match=r"in\.mcap: the rgbd backend needs sensor depth, but none of its 3"):
        check_backend_inputs(Path("in.mcap"), _Source([1, 2, 3], {}), PipelineConfig(), announce=False)
    check_backend_inputs(Path("in.mcap"), _Source([1, 2, 3], {1: 1, 3: 4}), PipelineConfig(), announce=True)
    assert "1 of 3 colour frames have no depth" in capsys.readouterr().err
    vggt = PipelineConfig()
    vggt.geometry.backend = "vggt"
    check_backend_inputs(Path("in.mcap"), _Source([1, 2, 3], {}), vggt, announce=False)  # RGB-only is fine
