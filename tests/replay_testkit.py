"""Test doubles for replay / diff / eval / regress: tiny input MCAPs and a scripted, deterministic pipeline.

The scripted pipeline returns the ground-truth poses with a planted offset, a few map points from the
depth, and objects following a fixed script, so every output channel has known content.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from data_schemas import topics as T
from data_schemas.json_messages import change_events_message, object_states_message, seat_answers_message
from data_schemas.messages import calibration, compressed_image, depth_image_metres, pose_in_frame
from data_schemas.records import CameraIntrinsics, ChangeEvent, ObjectState, SeatAnswer
from data_schemas.writer import McapWriter
from scenevggt.block_types import BlockResult, FramePose

T0_NS = 1_700_000_000_000_000_000
PERIOD_NS = 33_333_333
PLANTED_OFFSET = np.array([0.01, -0.02, 0.005])
W, H = 32, 24
INTRINSICS = CameraIntrinsics(W, H, 30.0, 30.0, 15.5, 11.5)


def gt_pose(i: int) -> np.ndarray:
    """A smooth arc with some rotation about y, so alignment / rotation errors are non-trivial."""
    a = 0.05 * i
    T_ = np.eye(4)
    T_[:3, :3] = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    T_[:3, 3] = [0.1 * i, 0.02 * np.sin(i), 0.03 * i * i / 10]
    return T_


def make_input(path: Path, frames: int = 12, *, with_depth: bool = True, with_calibration: bool = True,
               with_color: bool = True, with_gt: bool = True, with_gt_objects: bool = False,
               period_ns: int = PERIOD_NS) -> Path:
    """A small valid recording: PNG colour, 32FC1 depth, calibration, GT poses (and optional GT objects)."""
    with McapWriter(path, {"source_format": "test", "sequence": "replay_testkit"}) as w:
        if with_calibration:
            w.write(T.COLOR_CALIBRATION, calibration(T0_NS, T.CAMERA_FRAME, INTRINSICS), T0_NS)
        for i in range(frames):
            t = T0_NS + i * period_ns
            rgb = np.zeros((H, W, 3), dtype=np.uint8)
            rgb[..., 0] = (np.arange(W) * 7 + i * 3) % 256
            rgb[..., 1] = (np.arange(H)[:, None] * 11 + i) % 256
            rgb[..., 2] = (40 + i) % 256
            ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
            assert ok
            if with_color:
                w.write(T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, png.tobytes(), "png"), t)
            if with_depth:
                depth = np.full((H, W), 1.5 + 0.01 * i, dtype=np.float32)
                depth[0, 0] = np.nan
                w.write(T.DEPTH_IMAGE, depth_image_metres(t + 1_000_000, T.CAMERA_FRAME, depth), t + 1_000_000)
            if with_gt:
                w.write(T.GT_POSE, pose_in_frame(t, T.WORLD_FRAME, gt_pose(i)), t)
        if with_gt_objects:
            for t, objs, events, seats in scripted_objects_timeline(frames, period_ns):
                w.write(T.GT_OBJECTS, object_states_message(t, objs), t)
                w.write(T.GT_EVENTS, change_events_message(t, events), t)
                w.write(T.GT_SEATS, seat_answers_message(t, seats), t)
    return path


def _obj(object_id, cls, state, pos, t_first, t_last, conf=0.9):
    pos = tuple(float(v) for v in pos)
    lo = tuple(v - 0.2 for v in pos)
    hi = tuple(v + 0.2 for v in pos)
    return ObjectState(object_id, cls, state, conf, pos, lo, hi, t_first, t_last, None, None)


def scripted_objects(block_index: int, t_ns: int, t_first: int) -> tuple[list[ObjectState], list[ChangeEvent],
                                                                           list[SeatAnswer]]:
    """Block 0: chair + person appear; block 1: person RETAINED; block 2+: person REMOVED, bag appears."""
    chair = _obj(1, "chair", "RECENT", (1.0, 0.0, 2.0), t_first, t_ns)
    objs, events = [chair], []
    if block_index == 0:
        objs.append(_obj(2, "person", "RECENT", (0.5, 0.0, 3.0), t_first, t_ns))
        events += [ChangeEvent(t_ns, 1, "chair", "appeared", chair.position),
                   ChangeEvent(t_ns, 2, "person", "appeared", (0.5, 0.0, 3.0))]
    elif block_index == 1:
        objs.append(_obj(2, "person", "RETAINED", (0.5, 0.0, 3.0), t_first, t_first + PERIOD_NS, 0.6))
        events.append(ChangeEvent(t_ns, 2, "person", "left_view", (0.5, 0.0, 3.0)))
    else:
        objs.append(_obj(2, "person", "REMOVED", (0.5, 0.0, 3.0), t_first, t_first + PERIOD_NS, 0.2))
        objs.append(_obj(3, "backpack", "RECENT", (2.0, 0.5, 1.0), t_ns, t_ns))
        if block_index == 2:
            events += [ChangeEvent(t_ns, 2, "person", "removed", (0.5, 0.0, 3.0)),
                       ChangeEvent(t_ns, 3, "backpack", "appeared", (2.0, 0.5, 1.0))]
    seats = [SeatAnswer(1, "chair", "free" if block_index != 0 else "occupied", chair.position, 1.5, 10.0,
                        [2] if block_index == 0 else [])]
    return objs, events, seats


def scripted_objects_timeline(frames: int, period_ns: int, block_size: int = 4):
    """GT channels matching what the scripted pipeline outputs (block times = block's last frame)."""
    out = []
    for b in range((frames + block_size - 1) // block_size):
        last = min(frames, (b + 1) * block_size) - 1
        t = T0_NS + last * period_ns
        objs, events, seats = scripted_objects(b, t, T0_NS)
        out.append((t, objs, events, seats))
    return out


class ScriptedPipeline:
    """Deterministic stand-in for the real pipeline (the `Pipeline` protocol)."""

    weights_digest = "0" * 64

    def __init__(self, block_size: int = 4, offset: np.ndarray = PLANTED_OFFSET, *, interrupt_at: int | None = None,
                 points_per_frame: int = 5, seed: int = 0) -> None:
        self.block_size = block_size
        self.offset = np.asarray(offset, dtype=np.float64)
        self.interrupt_at = interrupt_at
        self.points_per_frame = points_per_frame
        self.seed = seed
        self._buffer = []
        self._block = 0
        self._seen = 0
        self._t_first = None

    def push(self, frame):
        if self.interrupt_at is not None and self._seen == self.interrupt_at:
            raise KeyboardInterrupt
        self._seen += 1
        if self._t_first is None:
            self._t_first = frame.timestamp_ns
        self._buffer.append(frame)
        if len(self._buffer) >= self.block_size:
            return self._emit()
        return None

    def finish(self):
        return self._emit() if self._buffer else None

    def _emit(self) -> BlockResult:
        started = time.perf_counter()
        frames, self._buffer = self._buffer, []
        rng = np.random.default_rng(self.seed + self._block)
        poses, points, colors = [], [], []
        for f in frames:
            gt = f.gt_T_world_camera if f.gt_T_world_camera is not None else np.eye(4)
            raw = gt.copy()
            raw[:3, 3] += self.offset
            smooth = raw.copy()
            smooth[:3, 3] += 0.001
            ids = np.zeros((f.intrinsics.height, f.intrinsics.width), dtype=np.uint16)
            ids[2:6, 3:9] = 1 + self._block
            poses.append(FramePose(f.index, f.timestamp_ns, raw, smooth, ids))
            pix = rng.integers(0, [f.intrinsics.width, f.intrinsics.height], size=(self.points_per_frame, 2))
            z = f.depth[pix[:, 1], pix[:, 0]] if f.depth is not None else np.ones(len(pix))
            z = np.nan_to_num(z, nan=1.0)
            cam = np.stack([(pix[:, 0] - f.intrinsics.cx) / f.intrinsics.fx * z,
                            (pix[:, 1] - f.intrinsics.cy) / f.intrinsics.fy * z, z], axis=1)
            points.append(cam @ raw[:3, :3].T + raw[:3, 3])
            colors.append(f.rgb[pix[:, 1], pix[:, 0]])
        t = frames[-1].timestamp_ns
        objs, events, seats = scripted_objects(self._block, t, self._t_first)
        result = BlockResult(self._block, t, poses, np.concatenate(points).astype(np.float32),
                             np.concatenate(colors).astype(np.uint8), poses[-1].T_world_camera_raw, objs, events,
                             seats, {"pipeline.block_s": time.perf_counter() - started})
        self._block += 1
        return result


def make_pipeline(config) -> ScriptedPipeline:
    """`module:function` factory for suites / `--pipeline` (block size from the config)."""
    return ScriptedPipeline(block_size=config.geometry.block_size, seed=config.seed)


def make_pipeline_shifted(config) -> ScriptedPipeline:
    """A 'changed pipeline': poses 5 cm off the scripted one (regress must catch it)."""
    return ScriptedPipeline(block_size=config.geometry.block_size, seed=config.seed,
                            offset=PLANTED_OFFSET + np.array([0.05, 0.0, 0.0]))


def make_pipeline_interrupting(config) -> ScriptedPipeline:
    """Raises KeyboardInterrupt when the 6th frame is pushed (as Ctrl-C would)."""
    return ScriptedPipeline(block_size=config.geometry.block_size, seed=config.seed, interrupt_at=5)


def replay_to(input_path: Path, output_path: Path, *, block_size: int = 4, pipeline=None, **options):
    """Replay with the scripted pipeline (progress off)."""
    from scenevggt.config import PipelineConfig
    from scenevggt.replay import ReplayOptions, replay

    config = PipelineConfig()
    config.geometry.block_size = block_size
    config.threads = 1
    options.setdefault("progress", False)
    return replay(input_path, output_path, config, ReplayOptions(**options),
                  pipeline=pipeline or ScriptedPipeline(block_size))
