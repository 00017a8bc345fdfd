"""The `rgbd` geometry backend: sensor depth, keyframe-based dense RGB-D tracking, Lucas-Kanade tracks. CPU.

Poses come from one continuous `KeyframeTracker` that outlives the lists: each frame is tracked once,
when it first appears (the keyframes a list repeats from the previous one keep their pose), and a list's
poses are that track seen from the list's first frame. So block boundaries add no drift, and the stream
anchors each list on the raw keyframe pose (`ListPrediction.continuous`). Where the pose graph closed a loop
while a list's new frames were tracked, the frames tracked before it are moved with their keyframes to where
the graph put them (`rgbd_reanchor`): the whole block leaves in the graph's latest state, at no extra latency.
After the run, `revised_poses` moves every frame with its keyframe to the graph's last state (the final
trajectory: loops closed after a block left correct it too).
Colour frames without depth are tracked photometrically against the last frame with depth; they get no depth
(confidence at the floor, so they add nothing to the map) and are counted in `colour_only_frames`.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from data_schemas.records import Frame

from scenevggt.block_types import ListPrediction, RevisedPoses, TrackResult
from .config import GeometryConfig
from .flow_tracks import track_points
from .pose_log import PoseLog
from .rgbd_odometry import downsample
from .rgbd_tracker import KeyframeTracker, TrackedFrame, TrackerSettings, reanchored
from .sensor_depth import depth_confidence, depth_on_colour_grid, device_confidence_on_colour_grid


def tracker_settings(cfg: GeometryConfig) -> TrackerSettings:
    return TrackerSettings(method=cfg.rgbd_method, subpixel=cfg.rgbd_subpixel, iterations=cfg.rgbd_iterations,
                           depth_max=cfg.rgbd_depth_max,
                           min_fitness=cfg.rgbd_min_fitness, renew_overlap=cfg.rgbd_renew_overlap,
                           keyframe_angle_deg=cfg.rgbd_keyframe_angle_deg,
                           keyframe_distance_m=cfg.rgbd_keyframe_distance_m,
                           keyframe_interval=cfg.rgbd_keyframe_interval, edge_jump=cfg.rgbd_edge_jump,
                           compensate_depth_time=cfg.rgbd_depth_time, sharp_speed_deg_s=cfg.rgbd_sharp_speed_deg_s,
                           realign_levels=cfg.rgbd_realign_levels,
                           shutter_realign_px=cfg.rgbd_shutter_realign_px)


@dataclass
class _Tracked:
    """One frame's tracking, done once, when the frame is first seen (announced or listed)."""

    depth: np.ndarray  # on the colour grid, NaN invalid (all NaN without sensor depth)
    confidence: np.ndarray
    result: TrackedFrame
    # The graph's `optimised` as of this frame: a new dict at each optimisation, so the same object means none since.
    optimised: dict[int, np.ndarray] | None
    colour_only: bool
    failures: int  # the tracker's failure count after this frame
    depth_s: float
    odometry_s: float


class RGBDBackend:
    """Frames are tracked on one worker thread, in the order they are first seen, and their depth is prepared
    on another, a frame ahead: numpy, OpenCV and Open3D's odometry release the GIL.

    A driver that knows the coming frames announces them (`prefetch`, in push order), so the next block is
    tracked while the pipeline maps and writes the last one. The tracker sees the same frames in the same
    order either way: the same output.
    """

    name = "rgbd"

    def __init__(self, config: GeometryConfig) -> None:
        self.config = config
        self.tracker = KeyframeTracker(tracker_settings(config))
        self._poses: dict[int, np.ndarray] = {}  # frame index -> tracked pose (frames of the last list)
        self.colour_only_frames: list[int] = []  # frames of the last list tracked without depth (first seen there)
        self.status: dict[int, str] = {}  # frame index -> tracker status (frames of the last list)
        self._depths: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # frame index -> (depth, confidence), last list
        self._failures = 0  # as of the last frame of the last list
        self._pending: dict[int, Future[_Tracked]] = {}  # announced frames, tracked or being tracked
        self._lock = threading.Lock()
        self._depth_worker: ThreadPoolExecutor | None = None
        self._track_worker: ThreadPoolExecutor | None = None
        # Every listed frame's anchor for `revised_poses`: (index, its keyframe or -1), (its pose relative to that
        # keyframe, the pose listed)
        self._anchors = PoseLog(ints=2, poses=2)

    @property
    def failures(self) -> int:
        return self._failures

    def _sensor_depth(self, f: Frame) -> tuple[np.ndarray, np.ndarray, tuple, float]:
        """The frame's depth on the colour grid, its confidence, the tracker's input at the working resolution,
        and the seconds they took."""
        t0 = time.perf_counter()
        sensor = depth_on_colour_grid(f)
        if sensor is None:
            d = np.full((f.intrinsics.height, f.intrinsics.width), np.nan, np.float32)
            c = np.ones(d.shape, np.float32)  # the floor: unusable
        else:
            d, c = sensor, depth_confidence(sensor, device_confidence_on_colour_grid(f))
        small = downsample(f.rgb, sensor, f.intrinsics, self.config.rgbd_width)
        return d, c, small, time.perf_counter() - t0

    def _track(self, f: Frame, depth_job: Future) -> _Tracked:
        d, c, (rgb, small_depth, K), depth_s = depth_job.result()
        t0 = time.perf_counter()
        readout = f.color_readout_s if self.config.rgbd_readout_s is None else self.config.rgbd_readout_s
        result = self.tracker.track(rgb, small_depth, K, f.timestamp_ns, f.depth_timestamp_ns, readout)
        return _Tracked(d, c, result, self.tracker.graph.optimised, f.depth is None, self.tracker.failures, depth_s,
                        time.perf_counter() - t0)

    def _submit(self, f: Frame) -> Future[_Tracked]:
        if self._track_worker is None or self._depth_worker is None:
            self._depth_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rgbd-depth")
            self._track_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rgbd-track")
        return self._track_worker.submit(self._track, f, self._depth_worker.submit(self._sensor_depth, f))

    def prefetch(self, frame: Frame) -> None:
        """Start tracking a frame that will be pushed (frames announced in push order, each once)."""
        with self._lock:
            if frame.index not in self._pending and frame.index not in self._poses:
                self._pending[frame.index] = self._submit(frame)

    def close(self) -> None:
        """Stop the workers; frames announced but never listed are dropped."""
        with self._lock:
            for worker in (self._track_worker, self._depth_worker):
                if worker is not None:
                    worker.shutdown(wait=True, cancel_futures=True)
            self._track_worker = self._depth_worker = None
            self._pending.clear()

    def revised_poses(self) -> RevisedPoses:
        """Every frame listed so far, as listed and as it is now: re-expressed through its keyframe's pose in the
        graph's last state (`KeyframeGraph.final_poses`), so loops closed after a frame left correct it too.
        Frames that hang from no keyframe keep their pose."""
        keyframes = self.tracker.graph.final_poses()
        rows = self._anchors.ints()
        T_keyframe_camera, listed = self._anchors.poses(0), self._anchors.poses(1)
        now = listed.copy()
        for i, keyframe in enumerate(rows[:, 1]):
            if keyframe >= 0 and int(keyframe) in keyframes:
                now[i] = keyframes[int(keyframe)] @ T_keyframe_camera[i]
        return RevisedPoses(rows[:, 0].copy(), listed, now)

    def predict(self, frames: list[Frame]) -> ListPrediction:
        t0 = time.perf_counter()
        depth_s = odometry_s = 0.0
        depths, confs = [], []
        status, colour_only = {}, []
        with self._lock:  # frames never announced are tracked now, in list order
            jobs = [None if f.index in self._poses else self._pending.pop(f.index, None) or self._submit(f)
                    for f in frames]
        new: list[tuple[int, _Tracked]] = []
        for f, job in zip(frames, jobs):
            if job is None:  # a keyframe the previous list had: the same frame, the same depth and pose
                d, c = self._depths[f.index]
                status[f.index] = self.status.get(f.index, "known")
            else:
                tracked = job.result()
                new.append((f.index, tracked))
                d, c = tracked.depth, tracked.confidence
                depth_s += tracked.depth_s
                odometry_s += tracked.odometry_s
                self._poses[f.index] = tracked.result.T_world_camera
                status[f.index] = tracked.result.status
                self._failures = tracked.failures
                if tracked.colour_only:
                    colour_only.append(f.index)
            depths.append(d)
            confs.append(c)
        if new and self.config.rgbd_reanchor:  # the graph as it stood after the list's last new frame
            last = new[-1][1]
            for index, tracked in new:
                if tracked.optimised is not last.optimised:  # an optimisation came after it
                    self._poses[index] = reanchored(tracked.result, last.optimised)
        for index, tracked in new:
            keyframe, relative = tracked.result.keyframe, tracked.result.T_keyframe_camera
            if keyframe is None or relative is None:
                keyframe, relative = -1, np.eye(4)
            self._anchors.append((index, keyframe), (relative, self._poses[index]))
        t1 = time.perf_counter()
        self._depths = {f.index: (d, c) for f, d, c in zip(frames, depths, confs)}
        depth = np.stack(depths).astype(np.float32, copy=False)  # float32 already: no second 13 MB copy
        conf = np.stack(confs)
        depth_s += time.perf_counter() - t1
        origin = np.linalg.inv(self._poses[frames[0].index])
        T_list_camera = np.stack([origin @ self._poses[f.index] for f in frames])
        self._poses = {f.index: self._poses[f.index] for f in frames}
        self.status = status
        self.colour_only_frames = colour_only
        intrinsics = [f.intrinsics for f in frames]
        rgbs = [f.rgb for f in frames]

        def track(query_points: np.ndarray) -> TrackResult:
            import cv2

            greys = [cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) for rgb in rgbs]
            return track_points(query_points, greys, depth, [K.K for K in intrinsics], T_list_camera)

        E = np.linalg.inv(T_list_camera)
        return ListPrediction(E_camera_world=E, depth=depth, depth_conf=conf, intrinsics=intrinsics, metric=True,
                              track=track, timings={"backend_depth_s": depth_s, "backend_odometry_s": odometry_s,
                                                    "backend_wait_s": t1 - t0},
                              continuous=True)
