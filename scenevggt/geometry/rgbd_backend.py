"""The `rgbd` geometry backend: sensor depth, keyframe-based dense RGB-D tracking, Lucas-Kanade tracks. CPU.

Poses come from one continuous `KeyframeTracker` that outlives the lists: each frame is tracked once,
when it first appears (the keyframes a list repeats from the previous one keep their pose), and a list's
poses are that track seen from the list's first frame. So block boundaries add no drift, and the stream
anchors each list on the raw keyframe pose (`ListPrediction.continuous`). Colour frames without depth are
tracked photometrically against the last frame with depth; they get no depth (confidence at the floor,
so they add nothing to the map) and are counted in `colour_only_frames`.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from data_schemas.records import Frame

from scenevggt.block_types import ListPrediction, TrackResult
from .config import GeometryConfig
from .flow_tracks import track_points
from .rgbd_odometry import downsample
from .rgbd_tracker import KeyframeTracker, TrackerSettings
from .sensor_depth import depth_confidence, depth_on_colour_grid, device_confidence_on_colour_grid


def tracker_settings(cfg: GeometryConfig) -> TrackerSettings:
    return TrackerSettings(method=cfg.rgbd_method, iterations=cfg.rgbd_iterations, depth_max=cfg.rgbd_depth_max,
                           min_fitness=cfg.rgbd_min_fitness, renew_overlap=cfg.rgbd_renew_overlap,
                           keyframe_angle_deg=cfg.rgbd_keyframe_angle_deg,
                           keyframe_distance_m=cfg.rgbd_keyframe_distance_m,
                           keyframe_interval=cfg.rgbd_keyframe_interval, edge_jump=cfg.rgbd_edge_jump,
                           compensate_depth_time=cfg.rgbd_depth_time, sharp_speed_deg_s=cfg.rgbd_sharp_speed_deg_s,
                           realign_levels=cfg.rgbd_realign_levels)


class RGBDBackend:
    name = "rgbd"

    def __init__(self, config: GeometryConfig) -> None:
        self.config = config
        self.tracker = KeyframeTracker(tracker_settings(config))
        self._poses: dict[int, np.ndarray] = {}  # frame index -> tracked pose (frames of the last list)
        self.colour_only_frames: list[int] = []  # frames of the last list tracked without depth (first seen there)
        self.status: dict[int, str] = {}  # frame index -> tracker status (frames of the last list)
        self._depths: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # frame index -> (depth, confidence), last list

    @property
    def failures(self) -> int:
        return self.tracker.failures

    def _sensor_depth(self, f: Frame, track: bool) -> tuple[np.ndarray, np.ndarray, tuple | None, float]:
        """The frame's depth on the colour grid, its confidence, the tracker's input at the working resolution
        (when `track`), and the seconds they took."""
        t0 = time.perf_counter()
        sensor = depth_on_colour_grid(f)
        if sensor is None:
            d = np.full((f.intrinsics.height, f.intrinsics.width), np.nan, np.float32)
            c = np.ones(d.shape, np.float32)  # the floor: unusable
        else:
            d, c = sensor, depth_confidence(sensor, device_confidence_on_colour_grid(f))
        small = downsample(f.rgb, sensor, f.intrinsics, self.config.rgbd_width) if track else None
        return d, c, small, time.perf_counter() - t0

    def predict(self, frames: list[Frame]) -> ListPrediction:
        cfg = self.config
        t0 = time.perf_counter()
        depth_s = 0.0
        depths, confs = [], []
        status, colour_only = {}, []
        # Depth and confidence are prepared on a worker thread, ahead of the tracker: numpy, OpenCV and Open3D's
        # odometry release the GIL, so a frame's depth work overlaps the registration of the one before it.
        # The same arrays, the same tracking order: the same output.
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="rgbd-depth") as worker:
            # A keyframe the previous list had is the same frame with the same depth: reused.
            jobs = [None if f.index in self._depths else worker.submit(self._sensor_depth, f, f.index not in self._poses)
                    for f in frames]
            for f, job in zip(frames, jobs):
                small = None
                if job is None:
                    d, c = self._depths[f.index]
                else:
                    d, c, small, seconds = job.result()
                    depth_s += seconds
                depths.append(d)
                confs.append(c)
                if f.index in self._poses:
                    status[f.index] = self.status.get(f.index, "known")
                    continue
                has_depth = f.depth is not None
                rgb, small_depth, K = small or downsample(f.rgb, d if has_depth else None, f.intrinsics, cfg.rgbd_width)
                result = self.tracker.track(rgb, small_depth, K, f.timestamp_ns, f.depth_timestamp_ns)
                self._poses[f.index] = result.T_world_camera
                status[f.index] = result.status
                if not has_depth:
                    colour_only.append(f.index)
        t1 = time.perf_counter()
        self._depths = {f.index: (d, c) for f, d, c in zip(frames, depths, confs)}
        depth = np.stack(depths).astype(np.float32, copy=False)  # float32 already: no second 13 MB copy
        conf = np.stack(confs)
        t2 = time.perf_counter()
        depth_s += t2 - t1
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
                              track=track, timings={"backend_depth_s": depth_s, "backend_odometry_s": t1 - t0},
                              continuous=True)
