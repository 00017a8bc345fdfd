"""The `rgbd` geometry backend: sensor depth, Open3D RGB-D odometry, Lucas-Kanade tracks. CPU, no weights.

Poses: every list frame is registered against an anchor frame of the list (frame 0 first), renewed
every `rgbd_keyframe_interval` frames or when a registration fails, so drift grows by one hop per
anchor rather than per frame. The poses of the previous list seed the initial guesses (the previous
keyframes and the frame before the block were all in it), which keeps gaps of a whole block converging.
"""

from __future__ import annotations

import time

import numpy as np

from data_schemas.records import Frame
from scenevggt.errors import PipelineError

from .backend import ListPrediction
from .config import GeometryConfig
from .flow_tracks import track_points
from .rgbd_odometry import OdometryImage, prepare, register
from .sensor_depth import depth_confidence, depth_on_colour_grid, device_confidence_on_colour_grid


class RGBDBackend:
    name = "rgbd"

    def __init__(self, config: GeometryConfig) -> None:
        self.config = config
        self._previous_poses: dict[int, np.ndarray] = {}  # frame index -> pose in the previous list
        self._images: dict[int, OdometryImage] = {}  # prepared images of the previous list (keyframes reuse)
        self.failures = 0

    def _prior(self, frames: list[Frame], poses: list[np.ndarray], i: int) -> np.ndarray:
        """Initial guess of frames[i]'s pose in the list, from the previous list or constant velocity."""
        prev = self._previous_poses
        f = frames[i].index
        origin = frames[0].index
        if origin in prev:
            base = np.linalg.inv(prev[origin])
            if f in prev:
                return base @ prev[f]
            if f - 1 in prev and f - 2 in prev:
                return base @ prev[f - 1] @ np.linalg.inv(prev[f - 2]) @ prev[f - 1]
            if f - 1 in prev:
                return base @ prev[f - 1]
        if i >= 2 and frames[i - 1].index == f - 1 and frames[i - 2].index == f - 2:
            return poses[i - 1] @ np.linalg.inv(poses[i - 2]) @ poses[i - 1]
        return poses[i - 1].copy()

    def predict(self, frames: list[Frame]) -> ListPrediction:
        cfg = self.config
        t0 = time.perf_counter()
        depths, confs = [], []
        for f in frames:
            d = depth_on_colour_grid(f)
            if d is None:
                raise PipelineError(f"the rgbd backend needs sensor depth, but frame {f.index} "
                                    f"(t={f.timestamp_ns} ns) has none; use --backend vggt for RGB-only input")
            depths.append(d)
            confs.append(depth_confidence(d, device_confidence_on_colour_grid(f)))
        depth = np.stack(depths).astype(np.float32)
        conf = np.stack(confs)
        t1 = time.perf_counter()
        images = [self._images.get(f.index) or prepare(f.rgb, d, f.intrinsics, cfg.rgbd_width)
                  for f, d in zip(frames, depths)]
        poses = [np.eye(4)]
        anchor = 0
        for i in range(1, len(frames)):
            guess = self._prior(frames, poses, i)
            outcome = register(images[anchor], images[i], np.linalg.inv(poses[anchor]) @ guess, cfg.rgbd_method,
                               cfg.rgbd_iterations, cfg.rgbd_depth_max, cfg.rgbd_min_fitness)
            if not outcome.ok and anchor != i - 1:
                anchor = i - 1  # too far from the anchor: restart from the latest frame
                outcome = register(images[anchor], images[i], np.linalg.inv(poses[anchor]) @ guess, cfg.rgbd_method,
                                   cfg.rgbd_iterations, cfg.rgbd_depth_max, cfg.rgbd_min_fitness)
            if outcome.ok:
                poses.append(poses[anchor] @ outcome.T_source_target)
            else:
                self.failures += 1
                poses.append(guess)  # keep the motion prior rather than a diverged solution
            if i - anchor >= cfg.rgbd_keyframe_interval:
                anchor = i
        t2 = time.perf_counter()
        T_list_camera = np.stack(poses)
        self._previous_poses = {f.index: T for f, T in zip(frames, T_list_camera)}
        self._images = {f.index: im for f, im in zip(frames, images)}
        intrinsics = [f.intrinsics for f in frames]
        rgbs = [f.rgb for f in frames]

        def track(query_points: np.ndarray):
            import cv2

            greys = [cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) for rgb in rgbs]
            return track_points(query_points, greys, depth, [K.K for K in intrinsics], T_list_camera)

        E = np.linalg.inv(T_list_camera)
        return ListPrediction(E_camera_world=E, depth=depth, depth_conf=conf, intrinsics=intrinsics, metric=True,
                              track=track, timings={"backend_depth_s": t1 - t0, "backend_odometry_s": t2 - t1})
