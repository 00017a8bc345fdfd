"""The synthetic recording as a stream of frames in memory (no I/O): what both writers consume."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from data_schemas.records import CameraIntrinsics, ChangeEvent, ObjectState, SeatAnswer

from . import colour_camera as C
from .config import SynthConfig
from .groundtruth import GroundTruthTracker
from .kinect_depth import kinect_depth
from .mask_noise import Detections, MaskNoise
from .path import CameraPath
from .render import Renderer
from .scene import build_world
from .script import SceneState, Timeline
from .sensor_timing import SensorTiming
from .sensors import degrade_depth, frame_rng, noisy_image, phone_confidence, quantise_depth
from .textures import build_atlas

BASE_FOCAL_PX = 525.0  # at 640 px width: the Kinect-like 62 deg horizontal field of view
BASE_WIDTH = 640
ROLLING_SHUTTER_KNOTS = 9  # poses per frame across the readout; rows in between are interpolated
_KINECT_DEPTH_STREAM, _KINECT_IMAGE_STREAM = 11, 12


def colour_intrinsics(config: SynthConfig) -> CameraIntrinsics:
    f = BASE_FOCAL_PX * config.width / BASE_WIDTH
    return CameraIntrinsics(config.width, config.height, f, f, (config.width - 1) / 2, (config.height - 1) / 2)


def depth_intrinsics(config: SynthConfig) -> CameraIntrinsics:
    colour = colour_intrinsics(config)
    return colour.scaled(*config.depth_size) if config.phone_depth else colour


@dataclass
class SynthFrame:
    index: int
    timestamp_ns: int
    rgb: np.ndarray  # uint8 HxWx3
    depth: np.ndarray | None  # float32 metres at depth_intrinsics' size, NaN = no measurement; None = colour only
    depth_timestamp_ns: int  # when the depth was captured (the colour stamp for the ideal sensor)
    depth_confidence: np.ndarray | None  # uint8 ARKit-like (phone depth only)
    intrinsics: CameraIntrinsics
    depth_intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray  # 4x4 camera-to-world, OpenCV axes, world z up
    instance_ids: np.ndarray  # uint16 HxW at colour size, 0 = structure: what is recorded (noisy or exact)
    instance_classes: dict[int, str]  # exact: objects present now; noisy: the ids in this frame's image
    classes_changed: bool  # the table differs from the previous frame's (always True for frame 0)
    instance_scores: dict[int, float] | None  # the noisy segmenter's scores (None for exact masks)
    objects: list[ObjectState]
    seats: list[SeatAnswer]
    events: list[ChangeEvent]


@dataclass
class View:
    """One rendered frame without ground-truth bookkeeping (what `SyntheticScene.view` returns)."""

    index: int
    timestamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray | None  # None: a colour frame without depth
    instance_ids: np.ndarray  # exact (ground truth)
    T_world_camera: np.ndarray
    state: SceneState
    depth_timestamp_ns: int = 0
    T_world_depth: np.ndarray | None = None  # the camera pose at the depth capture
    exposure: C.Exposure | None = None  # the colour camera's settings (kinect sensor only)
    detections: Detections | None = None  # the noisy segmenter's output (masks="noisy" only)


class SyntheticScene:
    """The scene, path and sensors of one config; `view(i)` renders any frame alone (random access)."""

    def __init__(self, config: SynthConfig, threads: int = 0) -> None:
        self.config = config
        self.world = build_world()
        self.renderer = Renderer(self.world, build_atlas(config.seed), threads=threads)
        self.path = CameraPath(config.frames, config.fps, config.seed, hand_held=config.realistic_sensor)
        self.timeline = Timeline(config.frames)
        self.intrinsics, self.depth_intrinsics = colour_intrinsics(config), depth_intrinsics(config)
        self.timing = SensorTiming(config.frames, config.fps, config.seed) if config.realistic_sensor else None
        self.mask_noise = MaskNoise(sorted(self.world.objects), config.frames, config.seed) \
            if config.masks == "noisy" else None
        self._meter = colour_intrinsics(config).scaled(*C.METER_SIZE)
        self._gains: list[float] = []
        self._luminances: list[float] = []

    def has_depth(self, index: int) -> bool:
        return self.timing is None or self.timing.has_depth(index)

    def depth_timestamp_ns(self, index: int) -> int:
        t = self.config.timestamp_ns(index)
        return t if self.timing is None else t + self.timing.depth_offset_ns(index)

    def gain(self, index: int) -> float:
        """The auto-exposure gain of frame `index` (meters frames 0..index once, then remembers)."""
        while len(self._gains) <= index:
            k = len(self._gains)
            state = self.timeline.state_at(k)
            meter = self.renderer.render(state.key, state.placements(), self.path.T_world_camera(k), self._meter)
            self._luminances.append(C.luminance(meter.rgb))
            self._gains = C.lagged_gains(self._luminances, self.config.fps)
        return self._gains[index]

    def _row_poses(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        h = self.intrinsics.height
        knots = np.linspace(0, h - 1, ROLLING_SHUTTER_KNOTS)
        poses = [self.path.T_world_camera(index + dt * self.config.fps)
                 for dt in np.interp(knots, np.arange(h), C.row_times_s(h))]
        R = np.stack([p[:3, :3] for p in poses])
        o = np.stack([p[:3, 3] for p in poses])
        rows = np.arange(h)
        R_rows = np.stack([[np.interp(rows, knots, R[:, a, b]) for b in range(3)] for a in range(3)]).transpose(2, 0, 1)
        o_rows = np.stack([np.interp(rows, knots, o[:, a]) for a in range(3)], axis=1)
        return R_rows, o_rows

    def view(self, index: int) -> View:
        if not 0 <= index < self.config.frames:
            raise IndexError(f"frame {index} outside 0..{self.config.frames - 1}")
        cfg = self.config
        state = self.timeline.state_at(index)
        placements = state.placements()
        T = self.path.T_world_camera(index)
        exposure = None
        if cfg.realistic_sensor:
            result = self.renderer.render_rows(state.key, placements, *self._row_poses(index), self.intrinsics)
            exposure = C.exposure_for(self.gain(index), self.path.angular_velocity(index), self.intrinsics.fx)
            rgb = C.expose(result.rgb, exposure, frame_rng(cfg.seed, index, _KINECT_IMAGE_STREAM))
            if cfg.image_noise > 0:
                rgb = noisy_image(rgb, cfg.image_noise, cfg.seed, index)
        else:
            result = self.renderer.render(state.key, placements, T, self.intrinsics)
            rgb = noisy_image(result.rgb, cfg.image_noise, cfg.seed, index)
        depth_ns = self.depth_timestamp_ns(index)
        T_depth = self.path.T_world_camera(index + (depth_ns - cfg.timestamp_ns(index)) * 1e-9 * cfg.fps) \
            if cfg.realistic_sensor else T
        depth = None
        if self.has_depth(index):
            depth = self._depth(index, state, placements, T_depth, result.depth)
        detections = None
        if self.mask_noise is not None:
            classes = {i: self.world.objects[i].class_name for i in placements}
            detections = self.mask_noise.detect(index, result.instance_ids, result.depth, classes)
        return View(index, cfg.timestamp_ns(index), rgb, depth, result.instance_ids, T, state, depth_ns, T_depth,
                    exposure, detections)

    def _depth(self, index: int, state: SceneState, placements, T_depth: np.ndarray,
               colour_depth: np.ndarray) -> np.ndarray:
        cfg = self.config
        if not cfg.realistic_sensor:
            depth = colour_depth if not cfg.phone_depth else self.renderer.depth(state.key, placements, T_depth,
                                                                                 self.depth_intrinsics)
            return degrade_depth(depth, cfg.effective_depth_noise, cfg.phone_depth, cfg.seed, index)
        ideal, reflectance = self.renderer.depth_with_reflectance(state.key, placements, T_depth, self.depth_intrinsics)
        if cfg.phone_depth:
            return degrade_depth(ideal, cfg.effective_depth_noise, True, cfg.seed, index)
        depth = kinect_depth(ideal, reflectance, frame_rng(cfg.seed, index, _KINECT_DEPTH_STREAM))
        if cfg.effective_depth_noise > 0:
            return degrade_depth(depth, cfg.effective_depth_noise, False, cfg.seed, index)
        return quantise_depth(depth)


def iter_synthetic_frames(config: SynthConfig, threads: int = 0) -> Iterator[SynthFrame]:
    """Render the whole story frame by frame (bounded memory: one frame at a time)."""
    scene = SyntheticScene(config, threads=threads)
    tracker = GroundTruthTracker(scene.world, scene.timeline)
    previous_classes: dict[int, str] | None = None
    for index in range(config.frames):
        v = scene.view(index)
        objects, seats, events = tracker.update(index, v.timestamp_ns, v.instance_ids, v.T_world_camera, v.state)
        if v.detections is None:
            ids, scores = v.instance_ids, None
            classes = {i: scene.world.objects[i].class_name for i in v.state.placements()}
        else:
            ids, classes, scores = v.detections.instance_ids, v.detections.classes, v.detections.scores
        yield SynthFrame(
            index=index, timestamp_ns=v.timestamp_ns, rgb=v.rgb, depth=v.depth, depth_timestamp_ns=v.depth_timestamp_ns,
            depth_confidence=phone_confidence(v.depth) if config.phone_depth and v.depth is not None else None,
            intrinsics=scene.intrinsics, depth_intrinsics=scene.depth_intrinsics, T_world_camera=v.T_world_camera,
            instance_ids=ids, instance_classes=classes, classes_changed=classes != previous_classes,
            instance_scores=scores, objects=objects, seats=seats, events=events)
        previous_classes = classes
