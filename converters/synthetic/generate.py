"""The synthetic recording as a stream of frames in memory (no I/O): what both writers consume."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from data_schemas.records import CameraIntrinsics, ChangeEvent, ObjectState, SeatAnswer

from .config import SynthConfig
from .groundtruth import GroundTruthTracker
from .path import CameraPath
from .render import Renderer
from .scene import build_world
from .script import SceneState, Timeline
from .sensors import degrade_depth, noisy_image, phone_confidence
from .textures import build_atlas

BASE_FOCAL_PX = 525.0  # at 640 px width: the Kinect-like 62 deg horizontal field of view
BASE_WIDTH = 640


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
    depth: np.ndarray  # float32 metres at depth_intrinsics' size, NaN = no measurement
    depth_confidence: np.ndarray | None  # uint8 ARKit-like (phone depth only)
    intrinsics: CameraIntrinsics
    depth_intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray  # 4x4 camera-to-world, OpenCV axes, world z up
    instance_ids: np.ndarray  # uint16 HxW at colour size, 0 = structure
    instance_classes: dict[int, str]  # objects present now
    classes_changed: bool  # the table differs from the previous frame's (always True for frame 0)
    objects: list[ObjectState]
    seats: list[SeatAnswer]
    events: list[ChangeEvent]


@dataclass
class View:
    """One rendered frame without ground-truth bookkeeping (what `SyntheticScene.view` returns)."""

    index: int
    timestamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray
    instance_ids: np.ndarray
    T_world_camera: np.ndarray
    state: SceneState


class SyntheticScene:
    """The scene, path and sensors of one config; `view(i)` renders any frame alone (random access)."""

    def __init__(self, config: SynthConfig, threads: int = 0) -> None:
        self.config = config
        self.world = build_world()
        self.renderer = Renderer(self.world, build_atlas(config.seed), threads=threads)
        self.path = CameraPath(config.frames, config.fps, config.seed)
        self.timeline = Timeline(config.frames)
        self.intrinsics, self.depth_intrinsics = colour_intrinsics(config), depth_intrinsics(config)

    def view(self, index: int) -> View:
        if not 0 <= index < self.config.frames:
            raise IndexError(f"frame {index} outside 0..{self.config.frames - 1}")
        cfg = self.config
        state = self.timeline.state_at(index)
        placements = state.placements()
        T = self.path.T_world_camera(index)
        result = self.renderer.render(state.key, placements, T, self.intrinsics)
        depth = result.depth if not cfg.phone_depth else self.renderer.depth(state.key, placements, T,
                                                                             self.depth_intrinsics)
        depth = degrade_depth(depth, cfg.effective_depth_noise, cfg.phone_depth, cfg.seed, index)
        rgb = noisy_image(result.rgb, cfg.image_noise, cfg.seed, index)
        return View(index, cfg.timestamp_ns(index), rgb, depth, result.instance_ids, T, state)


def iter_synthetic_frames(config: SynthConfig, threads: int = 0) -> Iterator[SynthFrame]:
    """Render the whole story frame by frame (bounded memory: one frame at a time)."""
    scene = SyntheticScene(config, threads=threads)
    tracker = GroundTruthTracker(scene.world, scene.timeline)
    previous_classes: dict[int, str] | None = None
    for index in range(config.frames):
        v = scene.view(index)
        objects, seats, events = tracker.update(index, v.timestamp_ns, v.instance_ids, v.T_world_camera, v.state)
        classes = {i: scene.world.objects[i].class_name for i in v.state.placements()}
        yield SynthFrame(
            index=index, timestamp_ns=v.timestamp_ns, rgb=v.rgb, depth=v.depth,
            depth_confidence=phone_confidence(v.depth) if config.phone_depth else None,
            intrinsics=scene.intrinsics, depth_intrinsics=scene.depth_intrinsics, T_world_camera=v.T_world_camera,
            instance_ids=v.instance_ids, instance_classes=classes, classes_changed=classes != previous_classes,
            objects=objects, seats=seats, events=events)
        previous_classes = classes
