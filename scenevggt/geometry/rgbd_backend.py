"""The `rgbd` geometry backend: sensor depth, Open3D RGB-D odometry, Lucas-Kanade tracks. CPU, no weights.

Poses: every list frame is registered against an anchor frame of the list (frame 0 first), renewed
every `rgbd_keyframe_interval` frames or as soon as the fitness against it drops below
`rgbd_renew_fitness` (a fast turn), so drift grows by one hop per anchor rather than per frame. A weak
registration is also tried against the frame just before (from the previous list for the first block
frame) and the better one kept. The poses of the previous list seed constant-velocity guesses (the
previous keyframes and the frames before the block were all in it), which keeps turns converging.
"""

from __future__ import annotations

import time

import numpy as np

from data_schemas.records import Frame
from scenevggt.errors import PipelineError

from scenevggt.block_types import ListPrediction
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
        """Initial guess of frames[i]'s pose in the list: its pose in the previous list, else constant velocity.

        The two frames before frames[i] may lie in this list, in the previous one or one in each (the first
        block frames follow a keyframe that need not be their neighbour); without a velocity at a fast turn
        odometry starts several degrees off and can settle in a false minimum.
        """
        prev = self._previous_poses
        f = frames[i].index
        origin = frames[0].index
        known = {frames[j].index: poses[j] for j in range(i)}
        if origin in prev:
            base = np.linalg.inv(prev[origin])
            if f in prev:
                return base @ prev[f]
            for g in (f - 1, f - 2):
                if g not in known and g in prev:
                    known[g] = base @ prev[g]
        if f - 1 in known and f - 2 in known:
            return known[f - 1] @ np.linalg.inv(known[f - 2]) @ known[f - 1]
        if f - 1 in known:
            return known[f - 1].copy()
        return poses[i - 1].copy()

    def _register(self, source: OdometryImage, T_list_source: np.ndarray, target: OdometryImage,
                  guess: np.ndarray) -> tuple[np.ndarray | None, float]:
        """Target's pose in the list via the source (None when odometry fails) and the fitness."""
        cfg = self.config
        outcome = register(source, target, np.linalg.inv(T_list_source) @ guess, cfg.rgbd_method, cfg.rgbd_iterations,
                           cfg.rgbd_depth_max, cfg.rgbd_min_fitness)
        if not outcome.ok:
            return None, -1.0
        return T_list_source @ outcome.T_source_target, outcome.fitness

    def _neighbour(self, frames: list[Frame], images: list[OdometryImage], poses: list[np.ndarray], i: int,
                   anchor: int) -> tuple[OdometryImage, np.ndarray] | None:
        """The frame just before frames[i] (in this list, else from the previous list) and its list pose."""
        f = frames[i].index
        if i >= 2:
            return None if anchor == i - 1 else (images[i - 1], poses[i - 1])
        prev, origin = self._previous_poses, frames[0].index
        if origin == f - 1 or f - 1 not in self._images or f - 1 not in prev or origin not in prev:
            return None
        return self._images[f - 1], np.linalg.inv(prev[origin]) @ prev[f - 1]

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
            pose, fitness = self._register(images[anchor], poses[anchor], images[i], guess)
            weak = fitness < cfg.rgbd_renew_fitness
            if weak:
                # Little overlap with the anchor (a fast turn): the frame just before is one small hop away,
                # and a low-fitness solution against a far anchor can be a false minimum.
                neighbour = self._neighbour(frames, images, poses, i, anchor)
                if neighbour is not None:
                    alt_pose, alt_fitness = self._register(*neighbour, images[i], guess)
                    if alt_fitness > fitness:
                        pose, fitness = alt_pose, alt_fitness
            if pose is None:
                self.failures += 1
                poses.append(guess)  # keep the motion prior rather than a diverged solution
            else:
                poses.append(pose)
            if (weak and pose is not None) or i - anchor >= cfg.rgbd_keyframe_interval:
                anchor = i  # renew before the overlap with the anchor gets too small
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
