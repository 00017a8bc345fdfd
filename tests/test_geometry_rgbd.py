"""The rgbd backend: odometry accuracy on the toy room and on real 7-Scenes frames, tracks, depth resampling."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.geometry.config import GeometryConfig
from scenevggt.geometry.rgbd_backend import RGBDBackend
from data_schemas.transforms import rotation_angle
from scenevggt.geometry.sensor_depth import depth_on_colour_grid
from scenevggt.testing.toy_scene import toy_frames


@pytest.fixture(scope="module")
def toy():
    return list(toy_frames(22, 320, 240))


def relative_errors(pred_E, frames):
    G = np.stack([f.gt_T_world_camera for f in frames])
    gt = np.linalg.inv(G[0]) @ G
    est = np.linalg.inv(pred_E)
    t_err = np.linalg.norm(est[:, :3, 3] - gt[:, :3, 3], axis=1)
    r_err = [np.degrees(rotation_angle(a[:3, :3].T @ b[:3, :3])) for a, b in zip(est, gt)]
    return t_err, np.array(r_err)


def test_odometry_tracks_the_toy_room(toy):
    backend = RGBDBackend(GeometryConfig(rgbd_width=0))
    pred = backend.predict(toy[:11])
    assert pred.metric and pred.depth.shape == (11, 240, 320)
    np.testing.assert_array_equal(pred.E_camera_world[0], np.eye(4))
    t_err, r_err = relative_errors(pred.E_camera_world, toy[:11])
    assert t_err.max() < 0.005 and r_err.max() < 0.2, (t_err, r_err)  # measured 1.7 mm, 0.063 deg
    assert backend.failures == 0


def test_next_list_with_a_gap_converges_from_the_previous_lists_poses(toy):
    backend = RGBDBackend(GeometryConfig(rgbd_width=0))
    backend.predict(toy[:11])
    lst = [toy[3]] + toy[11:22]  # keyframe from the previous block, then 8 frames later the new block
    pred = backend.predict(lst)
    t_err, r_err = relative_errors(pred.E_camera_world, lst)
    assert t_err.max() < 0.006 and r_err.max() < 0.3, (t_err, r_err)


def test_deterministic(toy):
    a = RGBDBackend(GeometryConfig()).predict(toy[:6]).E_camera_world
    b = RGBDBackend(GeometryConfig()).predict(toy[:6]).E_camera_world
    assert a.tobytes() == b.tobytes()


def test_tracks_follow_the_scene(toy):
    frames = toy[:8]
    pred = RGBDBackend(GeometryConfig()).predict(frames)
    ys, xs = np.mgrid[30:210:20, 30:290:20]
    query = np.stack([xs.ravel(), ys.ravel()], 1).astype(np.float64)
    tr = pred.track(query)
    assert tr.points.shape == (8, len(query), 2) and tr.visibility.shape == (8, len(query))
    np.testing.assert_allclose(tr.points[0], query)
    # Ground truth: unproject with the true depth, move with the true poses, project.
    K = frames[0].intrinsics.K
    z = frames[0].depth[query[:, 1].astype(int), query[:, 0].astype(int)]
    p0 = (np.linalg.inv(K) @ np.stack([query[:, 0], query[:, 1], np.ones(len(query))])).T * z[:, None]
    for s in range(1, 8):
        T = np.linalg.inv(frames[s].gt_T_world_camera) @ frames[0].gt_T_world_camera
        p = p0 @ T[:3, :3].T + T[:3, 3]
        uv = (p @ K.T)[:, :2] / p[:, 2:3]
        vis = tr.visibility[s] > 0
        assert vis.mean() > 0.8
        err = np.linalg.norm(tr.points[s][vis] - uv[vis], axis=1)
        assert np.median(err) < 0.5 and np.percentile(err, 95) < 2.0


def test_a_frame_without_depth_is_tracked_not_an_error(toy):
    f = toy[1]
    bare = Frame(index=1, timestamp_ns=f.timestamp_ns, rgb=f.rgb, intrinsics=f.intrinsics,
                 gt_T_world_camera=f.gt_T_world_camera)
    frames = [toy[0], bare, toy[2]]
    backend = RGBDBackend(GeometryConfig(rgbd_width=0))
    pred = backend.predict(frames)
    assert backend.colour_only_frames == [1] and backend.failures == 0
    t_err, r_err = relative_errors(pred.E_camera_world, frames)
    # Photometric alignment alone lands 5.5 mm off here (5.7 with Open3D's own pyramid, which varied between
    # runs); its starting guess, with no velocity yet after one frame, is the 10 mm the camera moved.
    assert t_err[1] < 0.008 and t_err[2] < 0.005 and r_err.max() < 0.3, (t_err, r_err)


def test_phone_depth_is_resampled_to_the_colour_grid():
    frames = list(toy_frames(2, 320, 240, depth_size=(128, 96)))
    full = list(toy_frames(2, 320, 240))
    d = depth_on_colour_grid(frames[0])
    assert d.shape == (240, 320)
    rel = np.abs(d - full[0].depth) / full[0].depth
    assert np.nanmedian(rel) < 0.01  # nearest sampling of a coarser grid: small except at edges
    assert np.isfinite(d).mean() > 0.99


def test_sensor_depth_with_other_intrinsics_maps_through_both_cameras():
    K = CameraIntrinsics(40, 30, 40.0, 40.0, 19.5, 14.5)
    Kd = CameraIntrinsics(40, 30, 20.0, 20.0, 19.5, 14.5)  # wider field of view, same size
    depth = np.tile(np.linspace(1.0, 2.0, 40, dtype=np.float32), (30, 1))
    f = Frame(index=0, timestamp_ns=0, rgb=np.zeros((30, 40, 3), np.uint8), intrinsics=K, depth=depth,
              depth_intrinsics=Kd)
    d = depth_on_colour_grid(f)
    # Colour pixel u sees the ray (u - cx)/fx; the depth camera sees it at (u - cx) * 20/40 + cx.
    u = 39
    ud = int(round((u - 19.5) * 0.5 + 19.5))
    assert d[10, u] == depth[10, ud]


def _sevenscenes(fixtures_dir):
    root = fixtures_dir / "sevenscenes_redkitchen_seq01_first10" / "seq-01"
    K = CameraIntrinsics(640, 480, 585.0, 585.0, 320.0, 240.0)
    frames = []
    for i in range(10):
        rgb = cv2.cvtColor(cv2.imread(str(root / f"frame-{i:06d}.color.jpg")), cv2.COLOR_BGR2RGB)
        raw = cv2.imread(str(root / f"frame-{i:06d}.depth.png"), cv2.IMREAD_UNCHANGED).astype(np.float32)
        depth = np.where((raw > 0) & (raw < 65535), raw / 1000.0, np.nan).astype(np.float32)
        pose = np.loadtxt(root / f"frame-{i:06d}.pose.txt")
        frames.append(Frame(index=i, timestamp_ns=i * 33_333_333, rgb=rgb, intrinsics=K, depth=depth,
                            depth_intrinsics=K, gt_T_world_camera=pose))
    return frames


def _warp(frame: Frame, T_new_old: np.ndarray) -> Frame:
    """The real frame seen from a planted viewpoint: forward-warp colour and depth with a z-buffer."""
    K = frame.intrinsics
    h, w = frame.depth.shape
    v, u = np.nonzero(np.isfinite(frame.depth))
    z = frame.depth[v, u].astype(np.float64)
    p = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], 1) @ T_new_old[:3, :3].T + T_new_old[:3, 3]
    un = np.round(p[:, 0] / p[:, 2] * K.fx + K.cx).astype(int)
    vn = np.round(p[:, 1] / p[:, 2] * K.fy + K.cy).astype(int)
    ok = (p[:, 2] > 0) & (un >= 0) & (un < w) & (vn >= 0) & (vn < h)
    order = np.argsort(-p[ok, 2])  # far first, so near points overwrite them
    rgb = np.zeros_like(frame.rgb)
    depth = np.full((h, w), np.nan, np.float32)
    idx = np.flatnonzero(ok)[order]
    rgb[vn[idx], un[idx]] = frame.rgb[v[idx], u[idx]]
    depth[vn[idx], un[idx]] = p[idx, 2]
    holes = ~np.isfinite(depth)
    rgb = np.where(holes[..., None], cv2.medianBlur(rgb, 3), rgb)  # fill single-pixel cracks
    return Frame(index=frame.index + 1, timestamp_ns=frame.timestamp_ns + 33_333_333, rgb=rgb, intrinsics=K,
                 depth=depth, depth_intrinsics=K)


def _motion(yaw_deg: float, t: list[float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = cv2.Rodrigues(np.array([0.0, np.radians(yaw_deg), 0.0]))[0]
    m[:3, 3] = t
    return m


def test_real_sevenscenes_frames_with_a_planted_drift(fixtures_dir):
    """The camera barely moves in these 10 frames (7 mm, 0.4 deg): an estimate that never moves would pass
    any bound the real motion allows. So each frame is seen from a planted extra motion (i * (4 mm right,
    2 mm forward, 0.3 deg yaw), 4.5 cm / 2.7 deg at the end) on top of its real pose."""
    real = _sevenscenes(fixtures_dir)
    frames = [real[0]]
    for i, f in enumerate(real[1:], 1):
        m = _motion(0.3 * i, [0.004 * i, 0.0, 0.002 * i])
        w = _warp(f, np.linalg.inv(m))
        frames.append(Frame(index=i, timestamp_ns=f.timestamp_ns, rgb=w.rgb, intrinsics=f.intrinsics, depth=w.depth,
                            depth_intrinsics=f.intrinsics, gt_T_world_camera=f.gt_T_world_camera @ m))
    pred = RGBDBackend(GeometryConfig()).predict(frames)

    def passes(E) -> bool:  # measured 4.8 mm, 0.20 deg
        t_err, r_err = relative_errors(E, frames)
        return bool(t_err.max() < 0.012 and r_err.max() < 0.5)

    assert passes(pred.E_camera_world), relative_errors(pred.E_camera_world, frames)
    assert not passes(np.tile(np.eye(4), (len(frames), 1, 1)))  # a static estimate: 42 mm, 2.4 deg


def test_real_texture_and_depth_recover_a_planted_motion(fixtures_dir):
    frame = _sevenscenes(fixtures_dir)[0]
    motion = _motion(2.0, [0.03, 0.0, 0.01])  # pose of the new camera in the old one: 3 cm right, 1 cm fwd, 2 deg yaw
    warped = _warp(frame, np.linalg.inv(motion))
    pred = RGBDBackend(GeometryConfig()).predict([frame, warped])
    est = np.linalg.inv(pred.E_camera_world[1])
    assert np.linalg.norm(est[:3, 3] - motion[:3, 3]) < 0.001  # measured 0.29 mm (a static estimate: 32 mm)
    assert np.degrees(rotation_angle(est[:3, :3].T @ motion[:3, :3])) < 0.07  # measured 0.023 deg
