"""The synthetic assistive scene: determinism, geometry, semantics, the scripted change, the MCAP contract."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from converters.synthetic import (SynthConfig, SynthConfigError, SyntheticScene, generate_synthetic_mcap,
                                  iter_synthetic_frames)
from converters.synthetic import scene as S
from converters.synthetic.config import EPOCH_NS
from converters.synthetic.groundtruth import seat_position
from converters.synthetic.path import CAMERA_HEIGHT_M, CameraPath
from converters.synthetic.script import Timeline
from data_schemas import FrameSource, McapFile
from data_schemas import topics as TOP
from data_schemas.errors import OutputError
from data_schemas.json_messages import decode_change_events, decode_object_states, decode_seat_answers

SMALL = SynthConfig(frames=60, width=160, height=120)
OCCUPANT_IDS = {S.PERSON_LEAVING, S.PERSON_STAYING, S.BACKPACK, S.HANDBAG}
CHAIR_GROUP = set(S.CHAIR_POSITIONS) | OCCUPANT_IDS


@pytest.fixture(scope="module")
def small_mcap(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("synth") / "small.mcap"
    generate_synthetic_mcap(path, SMALL)
    return path


@pytest.fixture(scope="module")
def small_frames():
    return list(iter_synthetic_frames(SMALL))


def test_same_seed_gives_identical_bytes_and_another_seed_does_not(tmp_path, assert_valid_mcap):
    config = SynthConfig(frames=12, width=96, height=72)
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    generate_synthetic_mcap(a, config)
    generate_synthetic_mcap(b, config)
    generate_synthetic_mcap(c, SynthConfig(frames=12, width=96, height=72, seed=5))
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()
    assert_valid_mcap(a)


def test_orb_finds_plenty_of_keypoints_at_640x480():
    """ORB (cv2.ORB_create(nfeatures=2000), default FAST threshold) on 8 frames spread over the story."""
    scene = SyntheticScene(SynthConfig())
    orb = cv2.ORB_create(nfeatures=2000)
    counts = []
    for index in np.linspace(0, 299, 8).astype(int):
        grey = cv2.cvtColor(scene.view(int(index)).rgb, cv2.COLOR_RGB2GRAY)
        counts.append(len(orb.detect(grey, None)))
    assert np.mean(counts) >= 500, counts
    assert min(counts) >= 300, counts


def test_floor_and_back_wall_depth_match_the_known_planes():
    config = SynthConfig(frames=300, width=160, height=120)
    scene = SyntheticScene(config)
    view = scene.view(0)
    intr = scene.intrinsics
    R, t = view.T_world_camera[:3, :3], view.T_world_camera[:3, 3]
    assert t[2] == pytest.approx(CAMERA_HEIGHT_M, abs=0.03)
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones(u.shape)], axis=-1) @ R.T
    floor_z = -t[2] / rays[..., 2]  # z-depth where each pixel's ray meets z = 0
    wall_z = (S.ROOM_MAX[0] - t[0]) / rays[..., 0]  # ... and the back wall x = 4.2
    structure = view.instance_ids == 0
    on_floor = structure & (rays[..., 2] < 0) & (np.abs(view.depth - floor_z) < 1e-3)
    on_wall = structure & (np.abs(view.depth - wall_z) < 1e-3)
    # the bottom rows look at the floor in front of the chairs; the top rows at the back wall
    assert on_floor[-10:].mean() > 0.95
    assert on_wall[:10].mean() > 0.9
    assert np.max(np.abs(view.depth[on_floor] - floor_z[on_floor])) < 2e-4
    # every back-projected pixel lies inside the room
    pts = t + rays * view.depth[..., None]
    assert np.all(pts.reshape(-1, 3) >= np.array(S.ROOM_MIN) - 1e-3)
    assert np.all(pts.reshape(-1, 3) <= np.array(S.ROOM_MAX) + 1e-3)


def test_chair_pixels_carry_chair_ids_and_the_ids_move_with_the_objects():
    scene = SyntheticScene(SynthConfig(frames=300, width=160, height=120))
    ids = scene.view(0).instance_ids
    present = set(np.unique(ids).tolist())
    assert set(S.CHAIR_POSITIONS) <= present
    assert {S.PERSON_LEAVING, S.PERSON_STAYING, S.BACKPACK, S.HANDBAG} <= present
    classes = scene.world.classes()
    assert {classes[i] for i in S.CHAIR_POSITIONS} == {"chair"}
    assert classes[S.PERSON_LEAVING] == classes[S.PERSON_STAYING] == "person"
    assert classes[S.BACKPACK] == "backpack" and classes[S.HANDBAG] == "handbag"
    end = scene.view(299).instance_ids
    assert S.PERSON_LEAVING not in np.unique(end)
    # the backpack now sits on chair 4 (back row, left): its pixels lie left of the handbag's (chair 6, right)
    cols = np.nonzero(end == S.BACKPACK)[1]
    assert cols.size and cols.mean() < np.nonzero(end == S.HANDBAG)[1].mean()


def test_camera_motion_is_hand_held_and_smooth():
    path = CameraPath(300, 30, seed=0)
    poses = [path.T_world_camera(i) for i in range(300)]
    rates, speeds = [], []
    for a, b in zip(poses, poses[1:]):
        dR = a[:3, :3].T @ b[:3, :3]
        rates.append(math.degrees(math.acos(np.clip((np.trace(dR) - 1) / 2, -1, 1))) * 30)
        speeds.append(np.linalg.norm(b[:3, 3] - a[:3, 3]) * 30)
    assert max(rates) < 60.0
    assert max(speeds) < 1.0
    heights = [T[2, 3] for T in poses]
    assert abs(np.mean(heights) - 1.5) < 0.02 and np.ptp(heights) < 0.06
    # the seed changes the tremor, deterministically
    assert np.allclose(CameraPath(300, 30, 0).T_world_camera(100), poses[100])
    assert not np.allclose(CameraPath(300, 30, 1).T_world_camera(100), poses[100])


def test_the_change_happens_while_the_chairs_are_out_of_view(small_frames):
    timeline = Timeline(SMALL.frames)
    p, b = timeline.person_leaves_frame, timeline.backpack_moves_frame
    assert p is not None and b is not None and p < b
    for f in small_frames[p - 1:b + 1]:  # the frames around both changes
        assert not CHAIR_GROUP & set(np.unique(f.instance_ids).tolist()), f.index
    # ... but the chairs are seen before and after
    assert set(S.CHAIR_POSITIONS) <= set(np.unique(small_frames[0].instance_ids).tolist())
    assert set(S.CHAIR_POSITIONS) <= set(np.unique(small_frames[-1].instance_ids).tolist())


def test_ground_truth_seats_objects_and_events(small_frames):
    free = lambda f: {s.seat_id for s in f.seats if s.status == "free"}  # noqa: E731
    assert free(small_frames[0]) == {2, 4}
    assert free(small_frames[-1]) == {1, 2, 3}
    seats = {s.seat_id: s for s in small_frames[-1].seats}
    assert seats[4].occupant_ids == [S.BACKPACK] and seats[5].occupant_ids == [S.PERSON_STAYING]
    assert np.allclose(seats[1].position, seat_position(1))
    timeline = Timeline(SMALL.frames)
    p, b = timeline.person_leaves_frame, timeline.backpack_moves_frame
    events = [(f.index, e) for f in small_frames for e in f.events]
    assert [(i, e.kind, e.object_id) for i, e in events] == [(p, "removed", S.PERSON_LEAVING), (b, "moved", S.BACKPACK)]
    assert all(e.timestamp_ns == small_frames[i].timestamp_ns for i, e in events)
    moved = events[1][1]
    assert "from_chair=3" in moved.detail and "to_chair=4" in moved.detail
    assert moved.from_position[0] == pytest.approx(S.CHAIR_POSITIONS[3][0] + 0.0, abs=0.2)
    assert moved.position[0] == pytest.approx(S.CHAIR_POSITIONS[4][0] + 0.0, abs=0.2)
    first = {o.object_id: o for o in small_frames[0].objects}
    assert all(first[c].state == "RECENT" for c in S.CHAIR_POSITIONS)
    during = {o.object_id: o for o in small_frames[b].objects}
    assert all(during[c].state == "RETAINED" for c in S.CHAIR_POSITIONS)
    assert during[S.PERSON_LEAVING].state == "REMOVED" and during[S.PERSON_LEAVING].confidence == 0.0
    last = {o.object_id: o for o in small_frames[-1].objects}
    assert last[S.PERSON_LEAVING].state == "REMOVED"
    assert last[S.PERSON_LEAVING].last_seen_ns < small_frames[p].timestamp_ns
    assert last[S.BACKPACK].state == "RECENT" and last[S.BACKPACK].first_seen_ns == small_frames[0].timestamp_ns
    assert last[S.BACKPACK].position[0] > S.CHAIR_POSITIONS[4][0] - 0.2  # at the back row now
    assert small_frames[0].classes_changed and small_frames[p].classes_changed
    assert S.PERSON_LEAVING not in small_frames[p].instance_classes
    assert sum(f.classes_changed for f in small_frames) == 2


def test_mcap_passes_doctor_and_reads_back_through_frame_source(small_mcap, small_frames, assert_valid_mcap):
    assert_valid_mcap(small_mcap)
    source = FrameSource(small_mcap)
    assert len(source) == SMALL.frames
    assert source.metadata["source_format"] == "synthetic"
    meta = McapFile(small_mcap).metadata()
    assert meta[TOP.SYNTHETIC_METADATA]["seed"] == "0" and meta[TOP.SYNTHETIC_METADATA]["frames"] == "60"
    assert meta[TOP.SYNTHETIC_METADATA]["resolution"] == "160x120"
    for frame, truth in zip(source, small_frames):
        assert frame.timestamp_ns == truth.timestamp_ns == EPOCH_NS + (frame.index * 1_000_000 // 30) * 1000
        assert np.array_equal(frame.rgb, truth.rgb)
        assert np.array_equal(frame.depth, truth.depth, equal_nan=True)
        assert np.array_equal(frame.instance_ids, truth.instance_ids)
        assert np.allclose(frame.gt_T_world_camera, truth.T_world_camera, atol=1e-9)
        assert frame.instance_classes == truth.instance_classes
        assert frame.intrinsics.fx == pytest.approx(525 * 160 / 640)
    mcap = McapFile(small_mcap)
    events = [e for m in mcap.messages([TOP.GT_EVENTS]) for e in decode_change_events(m.message)]
    assert [e.kind for e in events] == ["removed", "moved"]
    states = [decode_object_states(m.message) for m in mcap.messages([TOP.GT_OBJECTS])]
    seats = [decode_seat_answers(m.message) for m in mcap.messages([TOP.GT_SEATS])]
    assert len(states) == len(seats) == SMALL.frames
    assert {s.seat_id for s in seats[0] if s.status == "free"} == {2, 4}
    tf = list(mcap.messages([TOP.GT_TF]))
    assert tf[0].message.transforms[0].parent_frame_id == TOP.GT_WORLD_FRAME
    assert tf[0].message.transforms[0].child_frame_id == TOP.GT_CAMERA_FRAME


def test_phone_depth_has_its_own_size_calibration_noise_and_holes(tmp_path, assert_valid_mcap):
    config = SynthConfig(frames=8, width=160, height=120, phone_depth=True, image_noise=3.0)
    path = tmp_path / "phone.mcap"
    generate_synthetic_mcap(path, config)
    assert_valid_mcap(path)
    clean = SyntheticScene(SynthConfig(frames=8, width=256, height=192)).view(3)
    for frame in FrameSource(path):
        assert frame.depth.shape == (192, 256)
        assert (frame.depth_intrinsics.width, frame.depth_intrinsics.height) == (256, 192)
        assert frame.depth_intrinsics.fx == pytest.approx(525 * 256 / 640)
        assert frame.depth_confidence is not None and frame.depth_confidence.shape == (192, 256)
        holes = np.isnan(frame.depth).mean()
        assert 0.003 < holes < 0.5
        if frame.index == 3:  # same pose as a clean 256x192 render: noisy around it, ~1 % relative
            ok = np.isfinite(frame.depth)
            rel = frame.depth[ok] / clean.depth[ok] - 1
            assert 0.005 < np.std(rel) < 0.015 and abs(np.mean(rel)) < 0.002


def test_image_noise_is_seeded_and_bounded():
    clean = SyntheticScene(SynthConfig(frames=4, width=64, height=48)).view(1).rgb
    noisy1 = SyntheticScene(SynthConfig(frames=4, width=64, height=48, image_noise=4.0)).view(1).rgb
    noisy2 = SyntheticScene(SynthConfig(frames=4, width=64, height=48, image_noise=4.0)).view(1).rgb
    assert np.array_equal(noisy1, noisy2)
    diff = noisy1.astype(float) - clean
    assert 3.0 < diff.std() < 5.0


@pytest.mark.parametrize("kwargs, text", [
    ({"frames": 0}, "--frames must be at least 1"),
    ({"width": 4}, "width must be between"),
    ({"depth_noise": -0.1}, "--depth-noise"),
    ({"image_noise": -1}, "--image-noise"),
])
def test_bad_config_is_refused_clearly(kwargs, text):
    with pytest.raises(SynthConfigError, match=text):
        SynthConfig(**kwargs)


def test_existing_output_is_kept_without_force(tmp_path):
    path = tmp_path / "out.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(OutputError, match="already exists"):
        generate_synthetic_mcap(path, SynthConfig(frames=2, width=32, height=24))
    assert path.read_bytes() == b"precious"
    assert list(tmp_path.iterdir()) == [path]  # no temporary left behind
    generate_synthetic_mcap(path, SynthConfig(frames=2, width=32, height=24), force=True)
    assert len(FrameSource(path)) == 2


def test_cli_errors_are_one_line_with_exit_code_2(tmp_path, capsys):
    from scenevggt.cli import main

    out = tmp_path / "x.mcap"
    result = subprocess.run([sys.executable, "-m", "scenevggt", "synth", "-o", str(out), "--frames", "0"],
                            capture_output=True, text=True)
    assert result.returncode == 2 and "--frames must be at least 1" in result.stderr
    assert "Traceback" not in result.stderr and not out.exists()
    assert main(["synth", "-o", str(out), "--frames", "3", "--width", "32", "--height", "24"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["synth", str(out), "--frames", "3"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["synth", "--frames", "3"]) == 2
    assert "no output given" in capsys.readouterr().err


def _warp_depth(a, b, intr):
    """Predicted z of frame a's pixels in frame b (GT poses), and where they land."""
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones(u.shape)], axis=-1)
    pts_a = rays * a.depth[..., None]
    T_ba = np.linalg.inv(b.T_world_camera) @ a.T_world_camera
    pts_b = pts_a @ T_ba[:3, :3].T + T_ba[:3, 3]
    ub = np.rint(pts_b[..., 0] / pts_b[..., 2] * intr.fx + intr.cx).astype(int)
    vb = np.rint(pts_b[..., 1] / pts_b[..., 2] * intr.fy + intr.cy).astype(int)
    inside = (ub >= 0) & (ub < intr.width) & (vb >= 0) & (vb < intr.height)
    return pts_b[..., 2][inside], b.depth[vb[inside], ub[inside]]


def test_gt_poses_agree_with_the_rendered_geometry():
    """Frame a's depth moved by the GT relative pose predicts frame b's depth (up to occlusion / pixel rounding)."""
    scene = SyntheticScene(SynthConfig(frames=300, width=160, height=120))
    for i, j in [(0, 3), (100, 103), (200, 206)]:
        z_pred, z_b = _warp_depth(scene.view(i), scene.view(j), scene.intrinsics)
        assert np.mean(np.abs(z_pred - z_b) < 0.02 * z_b) > 0.9, (i, j)
        # a wrong convention (inverse relative pose) does not fit
        wrong = scene.view(j)
        wrong.T_world_camera = scene.view(i).T_world_camera @ np.linalg.inv(wrong.T_world_camera) @ \
            scene.view(i).T_world_camera
        if j - i >= 6:
            zp, zb = _warp_depth(scene.view(i), wrong, scene.intrinsics)
            assert np.mean(np.abs(zp - zb) < 0.02 * zb) < 0.9


def test_open3d_rgbd_odometry_tracks_consecutive_frames():
    """Open3D's hybrid RGB-D odometry at 320x240 recovers the GT frame-to-frame motion (30 Hz)."""
    import open3d as o3d

    scene = SyntheticScene(SynthConfig(width=320, height=240))
    K = scene.intrinsics
    intr = o3d.camera.PinholeCameraIntrinsic(K.width, K.height, K.fx, K.fy, K.cx, K.cy)

    def rgbd(view):
        return o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(view.rgb)),
            o3d.geometry.Image(np.nan_to_num(view.depth).astype(np.float32)), depth_scale=1.0, depth_trunc=8.0)

    option = o3d.pipelines.odometry.OdometryOption()
    option.depth_max = 8.0
    for i in (70, 120, 200, 250):  # turning away, looking at the table, turning back, back at the chairs
        a, b = scene.view(i), scene.view(i + 1)
        ok, T, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            rgbd(a), rgbd(b), intr, np.eye(4), o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm(), option)
        truth = np.linalg.inv(b.T_world_camera) @ a.T_world_camera
        E = np.linalg.inv(truth) @ T
        angle = math.degrees(math.acos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
        assert ok and angle < 0.2 and np.linalg.norm(E[:3, 3]) < 0.008, (i, angle, E[:3, 3])


def test_a_one_frame_recording_is_valid_and_has_no_change(tmp_path, assert_valid_mcap):
    path = tmp_path / "one.mcap"
    report = generate_synthetic_mcap(path, SynthConfig(frames=1, width=32, height=24))
    assert_valid_mcap(path)
    assert report.frames == 1 and "too few frames" in " ".join(report.notes)
    assert len(FrameSource(path)) == 1
    assert not list(McapFile(path).messages([TOP.GT_EVENTS]))


def test_a_failure_mid_render_leaves_nothing_at_the_target(tmp_path, monkeypatch):
    from converters.synthetic import generate as G

    real = G.SyntheticScene.view

    def failing(self, index):
        if index == 3:
            raise RuntimeError("renderer broke at frame 3")
        return real(self, index)

    monkeypatch.setattr(G.SyntheticScene, "view", failing)
    path = tmp_path / "broken.mcap"
    with pytest.raises(RuntimeError, match="frame 3"):
        generate_synthetic_mcap(path, SynthConfig(frames=6, width=32, height=24))
    assert list(tmp_path.iterdir()) == []
