"""The SceneVGGT pipeline: frames in, one BlockResult per block of n frames out (no I/O).

geometry (list = previous keyframes + block; metric, aligned, CCMA-smoothed) -> map (raw poses,
confidence-filtered, voxel-bounded) -> semantics (when a segmenter is configured) -> ego pose.
What outlives a block: the keyframe memory, the voxel map, the semantic stage's object memory.
"""

from __future__ import annotations

import os
import resource
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from data_schemas.records import Frame
from scenevggt.config import PipelineConfig
from scenevggt.block_types import BlockGeometry, BlockResult, FramePose, RevisedPoses
from scenevggt.errors import PipelineError
from scenevggt.geometry.backend import GeometryBackend
from scenevggt.geometry.backends import build_backend
from scenevggt.geometry.pose_log import PoseLog
from scenevggt.geometry.stream import GeometryStream
from scenevggt.geometry.unproject import unproject
from scenevggt.geometry.voxel_map import VoxelMap
from scenevggt.semantics.stage import SemanticStage

if TYPE_CHECKING:  # torch is imported only when a VGGT is built
    from scenevggt.model.vggt import VGGT


def set_thread_counts(threads: int) -> None:
    """Pin every library's thread pool to config.threads (OpenCV, torch if loaded, OpenMP for Open3D)."""
    threads = max(1, int(threads))
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))  # Open3D reads it when first imported
    import cv2

    cv2.setNumThreads(threads)
    import sys

    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class SceneVGGTPipeline:
    def __init__(self, config: PipelineConfig, backend: GeometryBackend | None = None, model: VGGT | None = None,
                 semantic_stage: SemanticStage | None = None) -> None:
        config.geometry.validate()  # TOML / --set values are assigned field by field, unchecked
        set_thread_counts(config.threads)
        if config.geometry.backend == "vggt" or model is not None:
            import torch

            torch.set_num_threads(max(1, int(config.threads)))
        self.config = config
        self.backend = backend if backend is not None else build_backend(config.geometry, config.device, model=model)
        self.geometry = GeometryStream(config.geometry, self.backend)
        self.map = VoxelMap(config.geometry.voxel_size)
        self.semantics = semantic_stage
        if self.semantics is None and config.semantics.segmenter != "none":
            self.semantics = SemanticStage(config.semantics, seed=config.seed)
        self._block: list[Frame] = []
        self._block_index = 0
        self._last_timestamp: int | None = None
        self._emitted = PoseLog(ints=2, poses=1)  # every emitted frame: (index, time), (raw pose), for the end

    #: What the two pose outputs mean (for output metadata and readers).
    POSE_DESCRIPTION = {
        "pose_raw": "backend pose, metric-scaled and aligned to the world through the shared keyframe(s); "
                    "the map is unprojected with it",
        "pose_smoothed": "the raw poses after CCMA per block (Hann kernel); the keyframes' smoothed poses "
                         "anchor the next block's alignment (geometry.anchor_pose)",
        "pose_final": "the raw poses as the backend's last state has them, written after the last block: the "
                      "rgbd backend moves each frame with its keyframe where the pose graph's later loop "
                      "closures put it; other backends keep the raw poses",
    }

    @property
    def weights_digest(self) -> str | None:
        """sha256 of the VGGT checkpoint in use (None for the rgbd backend or an injected model)."""
        info = getattr(self.backend, "weights_info", None)
        return getattr(info, "sha256", None)

    # ------------------------------------------------------------------ Pipeline protocol
    def push(self, frame: Frame) -> BlockResult | None:
        if self._last_timestamp is not None and frame.timestamp_ns <= self._last_timestamp:
            raise PipelineError(f"frame {frame.index} has timestamp {frame.timestamp_ns} ns, not after the previous "
                                f"frame's {self._last_timestamp} ns: frames must arrive in time order")
        self._last_timestamp = frame.timestamp_ns
        self._block.append(frame)
        if len(self._block) >= self.config.geometry.block_size:
            return self._process_block()
        return None

    def finish(self) -> BlockResult | None:
        """The trailing partial block is processed too (the authors' code drops it)."""
        return self._process_block() if self._block else None

    def final_trajectory(self) -> list[tuple[int, np.ndarray]]:
        """(time, T_world_camera) of every frame emitted so far, in time order, as the backend's last state has
        it: a backend that revises poses after they left (`revised_poses`: the rgbd backend's pose graph
        closing later loops) moves each raw pose by its revision, re-expressed in the world the block was
        aligned in; others keep the raw poses."""
        rows = self._emitted.ints()
        poses = self._emitted.poses(0)
        revise = getattr(self.backend, "revised_poses", None)
        if revise is not None:
            revised: RevisedPoses = revise()
            where = {int(f): i for i, f in enumerate(revised.frames)}
            for i, index in enumerate(rows[:, 0]):
                j = where.get(int(index))
                if j is not None:
                    poses[i] = poses[i] @ np.linalg.inv(revised.listed[j]) @ revised.now[j]
        order = np.argsort(rows[:, 1], kind="stable")
        return [(int(rows[i, 1]), poses[i]) for i in order]

    def prefetch(self, frame: Frame) -> None:
        """A frame that will be pushed next (drivers that read ahead announce each frame, in push order): a
        backend that can starts on it now."""
        announce = getattr(self.backend, "prefetch", None)
        if announce is not None:
            announce(frame)

    def close(self) -> None:
        """Stop the backend's worker threads (work on frames announced but never pushed is dropped)."""
        close = getattr(self.backend, "close", None)
        if close is not None:
            close()

    # ------------------------------------------------------------------ one block
    def _process_block(self) -> BlockResult:
        block, self._block = self._block, []
        t_start = time.perf_counter()
        stage = self.geometry.process(self._block_index, block)
        geometry: BlockGeometry = stage.geometry
        t_geometry = time.perf_counter()

        k = geometry.num_keyframes
        new_points, new_colors = self._update_map(geometry, stage.masks)
        t_map = time.perf_counter()

        instance_ids: list[np.ndarray | None] = [None] * len(block)
        objects, events, seats, semantic_diag = [], [], [], {}
        if self.semantics is not None:
            semantic = self.semantics.process(geometry)
            instance_ids = list(semantic.instance_ids)
            objects, events, seats = semantic.objects, semantic.events, semantic.seats
            semantic_diag = dict(getattr(semantic, "diagnostics", {}) or {})
        t_semantics = time.perf_counter()

        poses = [FramePose(frame_index=f.index, timestamp_ns=f.timestamp_ns,
                           T_world_camera_raw=geometry.T_world_camera_raw[k + i].copy(),
                           T_world_camera_smoothed=geometry.T_world_camera_smoothed[k + i].copy(),
                           instance_ids=instance_ids[i] if i < len(instance_ids) else None)
                 for i, f in enumerate(block)]
        for pose in poses:
            self._emitted.append((pose.frame_index, pose.timestamp_ns), (pose.T_world_camera_raw,))
        diagnostics: dict[str, Any] = {f"geometry.{name}": float(v) for name, v in stage.timings.items()}
        diagnostics.update({
            "geometry.total_s": t_geometry - t_start,
            "map.update_s": t_map - t_geometry,
            "semantics.stage_s": t_semantics - t_map,
            "block.total_s": t_semantics - t_start,
            "block.frames": float(len(block)),
            "block.list_frames": float(len(geometry.frames)),
            "geometry.scale": float(stage.scale),
            "geometry.scale_from_sensor": 1.0 if stage.scale_source == "sensor" else 0.0,
            "geometry.scale_from_keyframes": 1.0 if stage.scale_source == "keyframes" else 0.0,
            "map.voxels": float(len(self.map)),
            "map.new_points": float(len(new_points)),
            "memory.peak_rss_mb": _peak_rss_mb(),
        })
        failures = getattr(self.backend, "failures", None)
        if failures is not None:
            diagnostics["geometry.odometry_failures"] = float(failures)
        colour_only = getattr(self.backend, "colour_only_frames", None)
        if colour_only is not None:  # colour frames without depth, tracked photometrically
            in_block = {f.index for f in block}
            listed = [int(i) for i in colour_only if i in in_block]
            diagnostics["geometry.colour_only_frames"] = listed
            diagnostics["geometry.colour_only_count"] = float(len(listed))
        diagnostics.update({k_: float(v) for k_, v in semantic_diag.items()})
        result = BlockResult(block_index=self._block_index, timestamp_ns=block[-1].timestamp_ns, frames=poses,
                             map_points=new_points, map_colors=new_colors,
                             ego_T_world_camera=geometry.T_world_camera_raw[-1].copy(),
                             objects=objects, events=events, seats=seats, diagnostics=diagnostics)
        self._block_index += 1
        return result

    def _update_map(self, geometry: BlockGeometry, masks: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Unproject the block's frames (keyframes were added with their own block) with raw poses."""
        cfg = self.config.geometry
        k = geometry.num_keyframes
        pts, cols = [], []
        for j in range(k, len(geometry.frames)):
            p, c = unproject(geometry.depth[j], geometry.frames[j].rgb, geometry.intrinsics[j],
                             geometry.T_world_camera_raw[j], masks[j], cfg.map_stride, cfg.map_max_depth)
            pts.append(p)
            cols.append(c)
        if not pts:
            return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8)
        return self.map.insert(np.concatenate(pts), np.concatenate(cols))
