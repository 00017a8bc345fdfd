"""The streaming geometry stage: block in, metric and globally aligned list geometry out.

Per block (paper, Global alignment): list = previous keyframes + block -> backend -> scale -> Delta
through the shared keyframe(s) -> CCMA per block (raw poses kept for unprojection, smoothed ones
anchor the next list) -> keyframes of this block into the memory. Only the keyframe memory (k frames)
outlives a block.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from data_schemas.records import Frame
from scenevggt.block_types import BlockGeometry, ListPrediction

from .alignment import apply_delta, reference_delta, robust_delta, scale_extrinsics
from .backend import GeometryBackend
from .config import GeometryConfig
from .keyframes import block_keyframes
from .pose_smoothing import smooth_poses
from .scale import confidence_mask, frame_scale, list_scale, sensor_mask
from .sensor_depth import depth_on_colour_grid


@dataclass
class Keyframe:
    """A frame carried into the next list, with the global pose that anchors it."""

    frame: Frame
    E_anchor: np.ndarray  # world-to-camera extrinsic used as the alignment reference
    T_world_camera_raw: np.ndarray
    T_world_camera_smoothed: np.ndarray
    depth: np.ndarray  # scaled depth at colour resolution: the monocular scale reference
    mask: np.ndarray  # confident pixels of that depth


@dataclass
class StageOutput:
    geometry: BlockGeometry
    masks: list[np.ndarray]  # confident depth pixels per list frame (for the map)
    scale: float
    scale_source: str  # "none" (metric backend), "sensor", "keyframes"
    timings: dict[str, float]


class GeometryStream:
    def __init__(self, config: GeometryConfig, backend: GeometryBackend) -> None:
        self.config = config
        self.backend = backend
        self.memory: list[Keyframe] = []
        self.last_scale = 1.0  # fallback when a list offers nothing to measure its scale on

    def _scale(self, frames: list[Frame], pred: ListPrediction, masks: list[np.ndarray]) -> tuple[float, str]:
        cfg = self.config
        source = cfg.scale_source
        if source == "none" or (source == "auto" and pred.metric):
            return 1.0, "none"
        sensor = [depth_on_colour_grid(f) for f in frames] if source in ("auto", "sensor") else []
        if source == "sensor" or (source == "auto" and sensor and all(d is not None for d in sensor)):
            refs = [d if d is not None else np.full(pred.depth[0].shape, np.nan, np.float32) for d in sensor]
            full_masks = [m & sensor_mask(r, cfg.depth_near, cfg.depth_far) for m, r in zip(masks, refs)]
            s, _ = list_scale(pred.depth, refs, full_masks)
            if np.isfinite(s) and s > 0:
                return s, "sensor"
            # No usable sensor pixel in the whole list: keep the sequence's scale through the keyframes.
        # Monocular: fix this list's scale against the previous list's scaled depth of the shared keyframes.
        if not self.memory:
            return 1.0, "keyframes"
        scales = [frame_scale(pred.depth[j], kf.depth, masks[j] & kf.mask) for j, kf in enumerate(self.memory)]
        good = [s for s in scales if np.isfinite(s) and s > 0]
        return (float(np.median(good)) if good else self.last_scale), "keyframes"

    def process(self, block_index: int, block: list[Frame]) -> StageOutput:
        cfg = self.config
        timings: dict[str, float] = {}
        k = len(self.memory)
        frames = [kf.frame for kf in self.memory] + list(block)
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="keyframes") as worker:
            # The block's keyframes depend on its images only: counted (OpenCV's ORB, without the GIL) while the
            # backend runs.
            chosen_job = worker.submit(block_keyframes, list(block), cfg.keyframes, cfg.keyframe_strategy,
                                       cfg.orb_features, cfg.orb_width)
            t0 = time.perf_counter()
            pred = self.backend.predict(frames)
            t1 = time.perf_counter()
            chosen = chosen_job.result()
        timings["backend_s"] = t1 - t0
        timings.update(pred.timings)

        masks = [confidence_mask(c, cfg.conf_threshold, cfg.conf_drop_fraction) for c in pred.depth_conf]
        s, source = self._scale(frames, pred, masks)
        self.last_scale = s
        depth = pred.depth * np.float32(s) if s != 1.0 else pred.depth
        E = scale_extrinsics(pred.E_camera_world, s)
        t2 = time.perf_counter()
        timings["scale_s"] = t2 - t1

        if k:
            if cfg.alignment == "robust":
                delta = robust_delta(E[:k], np.stack([kf.E_anchor for kf in self.memory]))
            else:  # the rolling global reference: the first keyframe of the previous block
                delta = reference_delta(E[0], self.memory[0].E_anchor)
            E = apply_delta(E, delta)
        T_raw = np.linalg.inv(E)
        T_smooth = T_raw.copy()
        if k:
            T_smooth[:k] = np.stack([kf.T_world_camera_smoothed for kf in self.memory])
        if cfg.smoothing:
            T_smooth[k:] = smooth_poses(T_raw[k:], cfg.ccma_w_ma, cfg.ccma_w_cc, cfg.ccma_mode, cfg.ccma_kernel,
                                        cfg.rotation_smoothing)
        t3 = time.perf_counter()
        timings["align_smooth_s"] = t3 - t2

        anchor = T_smooth if cfg.anchor_pose == "smoothed" and not pred.continuous else T_raw
        self.memory = [Keyframe(frame=block[i], E_anchor=np.linalg.inv(anchor[k + i]), T_world_camera_raw=T_raw[k + i],
                                T_world_camera_smoothed=T_smooth[k + i], depth=depth[k + i], mask=masks[k + i])
                       for i in chosen]
        timings["keyframes_s"] = time.perf_counter() - t3

        geometry = BlockGeometry(block_index=block_index, frames=frames, num_keyframes=k, T_world_camera_raw=T_raw,
                                 T_world_camera_smoothed=T_smooth, depth=depth, depth_conf=pred.depth_conf,
                                 intrinsics=pred.intrinsics, track=pred.track)
        return StageOutput(geometry, masks, s, source, timings)
