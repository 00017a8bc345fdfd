"""The Kinect-like sensor model of the synthetic scene, each effect measured on rendered output."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from converters.synthetic import SynthConfig, SyntheticScene, generate_synthetic_mcap
from converters.synthetic import colour_camera as C
from converters.synthetic import kinect_depth as K
from converters.synthetic.path import CameraPath
from converters.synthetic.sensor_timing import COLOUR_ONLY_RATE, SensorTiming
from data_schemas import FrameSource, McapFile
from data_schemas import metadata as M
from data_schemas import topics as TOP

KINECT = SynthConfig(frames=300, width=320, height=240, sensor="kinect")
IDEAL = SynthConfig(frames=300, width=320, height=240)


@pytest.fixture(scope="module")
def scene() -> SyntheticScene:
    return SyntheticScene(KINECT)


@pytest.fixture(scope="module")
def chairs_view(scene):
    """A frame looking at the chairs, with the ideal depth at the depth frame's own pose beside it."""
    v = scene.view(12)
    ideal, reflectance = scene.renderer.depth_with_reflectance(v.state.key, v.state.placements(), v.T_world_depth,
                                                               scene.depth_intrinsics)
    return v, ideal, reflectance


def _fastest_frame(path: CameraPath, frames: int) -> int:
    return int(np.argmax([np.linalg.norm(path.angular_velocity(i)) for i in range(frames)]))


def _gt_angular_speed_deg(poses: list[np.ndarray], fps: int) -> np.ndarray:
    """Per-frame angular speed from consecutive poses (rotation angle of R_i^T R_i+1 times fps)."""
    out = []
    for a, b in zip(poses, poses[1:]):
        c = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
        out.append(math.degrees(math.acos(np.clip(c, -1, 1))) * fps)
    return np.array(out)


# --- depth ---------------------------------------------------------------------------------------------

def test_depth_noise_grows_with_z_squared_at_the_documented_rate(chairs_view):
    v, ideal, _ = chairs_view
    ok = np.isfinite(v.depth) & np.isfinite(ideal)
    # disparity noise plus the 1/8 px rounding (uniform: step / sqrt(12)), in metres per z^2
    rate = math.hypot(K.DISPARITY_NOISE_PX, K.DISPARITY_STEP_PX / math.sqrt(12)) / K.FB
    stds = {}
    for lo, hi in ((2.0, 2.5), (3.0, 3.5), (3.5, 4.3)):
        m = ok & (ideal >= lo) & (ideal < hi)
        assert m.sum() > 1000, f"the view has depth between {lo} and {hi} m"
        residual = (v.depth - ideal)[m]
        stds[lo] = float(np.std(residual))
        assert float(np.std(residual / ideal[m] ** 2)) == pytest.approx(rate, rel=0.08)
    assert stds[3.5] / stds[2.0] == pytest.approx((3.9 / 2.25) ** 2, rel=0.15)  # ~z^2, not ~z (1.73)


def test_depth_takes_only_values_one_disparity_step_apart(chairs_view):
    v, ideal, _ = chairs_view
    z = v.depth[np.isfinite(v.depth)]
    steps = K.FB / z / K.DISPARITY_STEP_PX
    assert np.abs(steps - np.rint(steps)).max() < 0.05  # on the 1/8 px disparity grid (storage rounding aside)
    near = np.unique(z[(z > 2.4) & (z < 2.6)])
    assert len(near) > 5
    assert float(np.median(np.diff(near))) == pytest.approx(float(K.quantisation_step_m(2.5)), rel=0.08)


def test_depth_holes_outside_range_at_edges_on_far_and_dark_surfaces(chairs_view):
    v, ideal, reflectance = chairs_view
    lost = ~np.isfinite(v.depth)
    valid = v.depth[~lost]
    assert valid.min() >= K.MIN_RANGE_M and valid.max() <= K.MAX_RANGE_M
    assert (ideal > K.MAX_RANGE_M).sum() > 1000 and lost[ideal > K.MAX_RANGE_M].all()  # the far wall
    plain = np.isfinite(ideal) & ~K._edge_band(ideal) & (reflectance > K.DARK_START)
    near, far = plain & (ideal > 1.5) & (ideal < 3.0), plain & (ideal > 4.0) & (ideal <= 4.45)
    assert lost[near].mean() < 0.01  # speckle (0.2 %) only
    # linear fade from 0.25 at 4.0 m to 0.5 at 4.5 m, plus noise crossing the 4.5 m cut
    assert 0.3 < lost[far].mean() < 0.6
    edges = np.isfinite(ideal) & (ideal < 4.0) & K._edge_band(ideal)
    assert edges.sum() > 200 and lost[edges].all()
    dark = np.isfinite(ideal) & (ideal < 4.0) & ~K._edge_band(ideal) & (reflectance < K.DARK_FULL)
    grey = np.isfinite(ideal) & (ideal < 3.5) & ~K._edge_band(ideal) & (reflectance > 0.09) & (reflectance < 0.13)
    assert dark.sum() > 10 and lost[dark].mean() > 0.85
    assert grey.sum() > 100 and 0.2 < lost[grey].mean() < 0.8  # the ramp between DARK_FULL and DARK_START


def test_depth_is_captured_2_to_16_ms_after_colour_at_the_pose_of_its_own_time(scene, tmp_path):
    config = SynthConfig(frames=24, width=96, height=72, sensor="kinect", seed=3)
    path = tmp_path / "k.mcap"
    generate_synthetic_mcap(path, config)
    mcap = McapFile(path)
    colour = [m.log_time_ns for m in mcap.messages([TOP.COLOR_IMAGE])]
    depth = [m.log_time_ns for m in mcap.messages([TOP.DEPTH_IMAGE])]
    frames = list(FrameSource(path))
    offsets = [f.depth_timestamp_ns - f.timestamp_ns for f in frames if f.depth is not None]
    assert len(offsets) == len(depth) and set(depth) == {f.depth_timestamp_ns for f in frames if f.depth is not None}
    assert min(offsets) >= 2_000_000 and max(offsets) <= 16_000_000
    assert max(offsets) - min(offsets) > 3_000_000  # it drifts
    assert len(colour) == 24
    # the depth image is the scene at the depth instant: in the fast glance the colour pose is off
    i = int(np.argmax([np.linalg.norm(scene.path.angular_velocity(k)) * scene.timing.depth_offset_ns(k)
                       * scene.has_depth(k) for k in range(KINECT.frames)]))
    v = scene.view(i)
    at_depth, _ = scene.renderer.depth_with_reflectance(v.state.key, v.state.placements(), v.T_world_depth,
                                                        scene.depth_intrinsics)
    at_colour = scene.renderer.depth(v.state.key, v.state.placements(), v.T_world_camera, scene.depth_intrinsics)
    ok = np.isfinite(v.depth) & np.isfinite(at_depth) & np.isfinite(at_colour)
    sigma = math.hypot(K.DISPARITY_NOISE_PX, K.DISPARITY_STEP_PX / math.sqrt(12)) / K.FB * at_depth[ok] ** 2
    err_depth = np.abs(v.depth - at_depth)[ok] / sigma  # in sensor-noise sigmas
    err_colour = np.abs(v.depth - at_colour)[ok] / sigma
    assert np.median(err_depth) == pytest.approx(0.674, rel=0.1)  # the median |N(0, 1)|: only sensor noise
    assert np.mean(err_depth > 4) < 0.001  # Gaussian tail: 6e-5 measured
    assert np.mean(err_colour > 4) > 0.07  # 0.20 measured: 15 ms of a 180 deg/s glance


def test_colour_frames_without_depth_at_the_documented_rate(tmp_path):
    timing = SensorTiming(3000, 30, 0)
    rate = np.mean([not timing.has_depth(i) for i in range(3000)])
    assert rate == pytest.approx(COLOUR_ONLY_RATE, abs=0.012)
    assert all(SensorTiming(50, 30, s).has_depth(0) for s in range(20))
    config = SynthConfig(frames=60, width=64, height=48, sensor="kinect")
    missing = [i for i in range(60) if not SensorTiming(60, 30, 0).has_depth(i)]
    assert missing, "seed 0 has colour-only frames in its first 60"
    kept, dropped = tmp_path / "kept.mcap", tmp_path / "dropped.mcap"
    generate_synthetic_mcap(kept, config)
    generate_synthetic_mcap(dropped, SynthConfig(frames=60, width=64, height=48, sensor="kinect", drop_unpaired=True))
    frames = list(FrameSource(kept))
    assert len(frames) == 60 and [f.index for f in frames if f.depth is None] == missing
    meta = McapFile(kept).metadata()[TOP.RECORDING_METADATA]
    assert (meta[M.COLOR_FRAMES], meta[M.PAIRED_FRAMES]) == ("60", str(60 - len(missing)))
    assert all(f.depth is not None for f in FrameSource(dropped)) and len(FrameSource(dropped)) == 60 - len(missing)


# --- colour camera -------------------------------------------------------------------------------------

def _unblurred(scene: SyntheticScene, v) -> np.ndarray:
    result = scene.renderer.render_rows(v.state.key, v.state.placements(), *scene._row_poses(v.index), scene.intrinsics)
    return result.rgb.astype(np.float32) * np.float32(v.exposure.gain)


def _fitted_blur_px(reference: np.ndarray, observed: np.ndarray, direction: tuple[float, float]) -> float:
    """The line-blur length (along `direction`) that best turns the sharp render into the observed image."""
    d = np.array(direction) / np.hypot(*direction)
    best = (np.inf, 0.0)
    for length in np.arange(0.0, 30.0, 0.25):
        k = C.blur_kernel(*(d * length))
        img = reference if k is None else cv2.filter2D(reference, -1, k, borderType=cv2.BORDER_REFLECT)
        err = float(np.mean((np.clip(img, 0, 255) - observed)[8:-8, 8:-8] ** 2))
        best = min(best, (err, float(length)))
    return best[1]


def test_motion_blur_length_follows_angular_velocity_times_exposure(scene):
    fast = _fastest_frame(scene.path, KINECT.frames)
    f = scene.intrinsics.fx
    lengths = {}
    for i in (fast, 12):
        v = scene.view(i)
        # expected from the ground-truth poses alone: rotation over 2 ms around the frame, camera frame
        Ra, Rb = (scene.path.T_world_camera(i + s * 0.001 * KINECT.fps)[:3, :3] for s in (-1, 1))
        rotvec = cv2.Rodrigues(Ra.T @ Rb)[0].ravel() / 0.002
        expected = f * v.exposure.exposure_s * math.hypot(rotvec[0], rotvec[1])
        fitted = _fitted_blur_px(_unblurred(scene, v), v.rgb.astype(np.float32), v.exposure.blur_px
                                 if math.hypot(*v.exposure.blur_px) > 0 else (1.0, 0.0))
        lengths[i] = (expected, fitted)
    (exp_fast, fit_fast), (exp_slow, fit_slow) = lengths[fast], lengths[12]
    assert exp_fast > 8 and fit_fast == pytest.approx(exp_fast, abs=1.0)
    assert exp_slow < 1.5 and fit_slow < 1.5


def test_the_readout_is_in_the_recording_only_with_the_sensor_model(tmp_path):
    for sensor, expected in (("kinect", C.READOUT_S), ("ideal", 0.0)):
        path = tmp_path / f"{sensor}.mcap"
        generate_synthetic_mcap(path, SynthConfig(frames=2, width=64, height=48, sensor=sensor))
        assert float(McapFile(path).metadata()["recording"][M.COLOR_READOUT_S]) == expected
        assert [f.color_readout_s for f in FrameSource(path)] == [expected, expected]


def test_rolling_shutter_shears_rows_by_angular_velocity_times_readout(scene):
    i = _fastest_frame(scene.path, KINECT.frames)
    v = scene.view(i)
    rs = scene.renderer.render_rows(v.state.key, v.state.placements(), *scene._row_poses(i), scene.intrinsics).rgb
    gs = scene.renderer.render(v.state.key, v.state.placements(), v.T_world_camera, scene.intrinsics).rgb
    grey = [cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float32) for img in (rs, gs)]
    h = scene.intrinsics.height
    shifts = {}
    for name, rows in (("top", slice(0, h // 6)), ("bottom", slice(h - h // 6, h))):
        (dx, _), _ = cv2.phaseCorrelate(grey[1][rows], grey[0][rows])
        shifts[name] = dx
    w_yaw = scene.path.angular_velocity(i)[1]
    band = (h - h // 6) / (h - 1) * C.READOUT_S  # time between the bands' centres
    expected = scene.intrinsics.fx * abs(w_yaw) * band
    assert expected > 10
    assert abs(shifts["top"] - shifts["bottom"]) == pytest.approx(expected, rel=0.15)
    assert shifts["top"] * shifts["bottom"] < 0  # the middle row is exposed at the stamp


def test_auto_exposure_gain_changes_with_the_view_and_scales_the_image(scene):
    gains = [scene.gain(i) for i in range(KINECT.frames)]
    assert max(gains) / min(gains) > 1.1
    for i in (12, 150):
        v = scene.view(i)
        sharp = scene.renderer.render_rows(v.state.key, v.state.placements(), *scene._row_poses(i),
                                           scene.intrinsics).rgb.astype(np.float32)
        unclipped = sharp * v.exposure.gain < 250
        ratio = v.rgb.astype(np.float32)[unclipped].mean() / sharp[unclipped].mean()
        assert ratio == pytest.approx(v.exposure.gain, rel=0.03)
    # a step in scene brightness: the gain moves 1 - exp(-1) of the way in AE_TAU_S
    fps, n = 30, round(30 * C.AE_TAU_S)
    g = C.lagged_gains([0.42] * 5 + [0.21] * 40, fps)
    assert g[4] == pytest.approx(1.0) and g[-1] == pytest.approx(2.0, rel=1e-3)
    assert (g[4 + n] - 1.0) == pytest.approx(1 - math.exp(-n / (fps * C.AE_TAU_S)), rel=0.02)


# --- motion --------------------------------------------------------------------------------------------

def test_hand_held_jitter_and_a_fast_turn_only_with_the_sensor_model():
    frames, fps = 300, 30
    kinect, ideal = CameraPath(frames, fps, 0, hand_held=True), CameraPath(frames, fps, 0)
    speed_k = _gt_angular_speed_deg([kinect.T_world_camera(i) for i in range(frames)], fps)
    speed_i = _gt_angular_speed_deg([ideal.T_world_camera(i) for i in range(frames)], fps)
    assert speed_k.max() >= 150 and speed_i.max() < 60

    def tremor_power(path: CameraPath) -> float:
        """RMS of the 8-12 Hz band of the yaw rate, sampled at 120 Hz over the first 2 s."""
        rates = np.array([path.angular_velocity(i / 4)[1] for i in range(240)])
        spectrum = np.abs(np.fft.rfft(rates - rates.mean())) / len(rates)
        hz = np.fft.rfftfreq(len(rates), 1 / 120)
        return float(np.sqrt((spectrum[(hz >= 8) & (hz <= 12)] ** 2).sum()))

    assert tremor_power(kinect) > 10 * tremor_power(ideal)
    assert math.degrees(tremor_power(kinect)) > 1.0  # deg/s of hand tremor


def test_kinect_scene_is_deterministic_and_seeded(tmp_path):
    config = SynthConfig(frames=8, width=64, height=48, sensor="kinect", masks="noisy")
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    generate_synthetic_mcap(a, config)
    generate_synthetic_mcap(b, config)
    generate_synthetic_mcap(c, SynthConfig(frames=8, width=64, height=48, sensor="kinect", masks="noisy", seed=1))
    assert a.read_bytes() == b.read_bytes() != c.read_bytes()
    alone = SyntheticScene(config).view(5)
    in_order = SyntheticScene(config)
    for i in range(6):
        last = in_order.view(i)
    assert np.array_equal(alone.rgb, last.rgb) and np.array_equal(alone.depth, last.depth, equal_nan=True)


def test_synth_command_defaults_to_the_realistic_scene_and_ideal_keeps_the_old_one(tmp_path, capsys):
    from scenevggt.cli import main

    real, ideal = tmp_path / "real.mcap", tmp_path / "ideal.mcap"
    small = ["--frames", "6", "--width", "48", "--height", "36"]
    assert main(["synth", "-o", str(real), *small]) == 0
    assert main(["synth", "-o", str(ideal), *small, "--sensor", "ideal", "--masks", "exact"]) == 0
    meta = {p: McapFile(p).metadata()[TOP.SYNTHETIC_METADATA] for p in (real, ideal)}
    assert (meta[real]["sensor"], meta[real]["masks"]) == ("kinect", "noisy")
    assert (meta[ideal]["sensor"], meta[ideal]["masks"]) == ("ideal", "exact")
    old = SynthConfig(frames=6, width=48, height=36)
    for f in FrameSource(ideal):
        v = SyntheticScene(old).view(f.index)
        assert f.depth_timestamp_ns == f.timestamp_ns
        assert np.array_equal(f.rgb, v.rgb) and np.array_equal(f.instance_ids, v.instance_ids)
    assert any(f.depth_timestamp_ns != f.timestamp_ns for f in FrameSource(real))
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(["synth", "-o", str(tmp_path / "x.mcap"), *small, "--sensor", "perfect"])
    assert exit_info.value.code == 2
    assert "--sensor" in capsys.readouterr().err


def test_tum_folder_of_the_kinect_scene_has_depth_at_its_own_stamps_and_gaps(tmp_path):
    from converters.synthetic import generate_synthetic_tum
    from converters.synthetic.write_tum import tum_stamp

    config = SynthConfig(frames=60, width=48, height=36, sensor="kinect")
    folder = tmp_path / "tum"
    report = generate_synthetic_tum(folder, config)
    rgb = [line.split()[0] for line in (folder / "rgb.txt").read_text().splitlines() if not line.startswith("#")]
    depth = [line.split()[0] for line in (folder / "depth.txt").read_text().splitlines() if not line.startswith("#")]
    timing = SensorTiming(60, 30, 0)
    expected = [tum_stamp(config.timestamp_ns(i) + timing.depth_offset_ns(i)) for i in range(60) if timing.has_depth(i)]
    assert len(rgb) == 60 and depth == expected and report.pairs == len(expected) < 60
    assert all((folder / "depth" / f"{s}.png").is_file() for s in depth)
