"""A Pipeline with ground-truth geometry and the real semantic stage: semantics measured on its own."""

from __future__ import annotations

import time

import numpy as np

from data_schemas.records import Frame
from scenevggt.block_types import BlockResult, FramePose
from scenevggt.config import PipelineConfig
from scenevggt.semantics.stage import SemanticStage

from .oracle_geometry import oracle_block


class OraclePipeline:
    """Blocks of `geometry.block_size` frames led by the previous list's last `geometry.keyframes` frames;
    poses and depth from the recording's ground truth (frames need gt_T_world_camera and depth)."""

    def __init__(self, config: PipelineConfig) -> None:
        self.config = config
        self.stage = SemanticStage(config.semantics, config.seed)
        self._carried: list[Frame] = []
        self._block: list[Frame] = []
        self._index = 0

    def push(self, frame: Frame) -> BlockResult | None:
        self._block.append(frame)
        return self._run() if len(self._block) >= self.config.geometry.block_size else None

    def finish(self) -> BlockResult | None:
        return self._run() if self._block else None

    def _run(self) -> BlockResult:
        t0 = time.perf_counter()
        geometry = oracle_block(self._index, self._carried + self._block, len(self._carried))
        t1 = time.perf_counter()
        result = self.stage.process(geometry)
        t2 = time.perf_counter()
        k = geometry.num_keyframes
        frames = [FramePose(f.index, f.timestamp_ns, geometry.T_world_camera_raw[k + i],
                            geometry.T_world_camera_smoothed[k + i], result.instance_ids[i])
                  for i, f in enumerate(geometry.block_frames)]
        diagnostics = dict(result.diagnostics)
        diagnostics.update({"geometry.total_s": t1 - t0, "semantics.stage_s": t2 - t1, "block.total_s": t2 - t0})
        out = BlockResult(self._index, frames[-1].timestamp_ns, frames, np.zeros((0, 3), np.float32),
                          np.zeros((0, 3), np.uint8), geometry.T_world_camera_raw[-1], result.objects, result.events,
                          result.seats, diagnostics)
        keep = max(0, self.config.geometry.keyframes)
        self._carried = (self._carried + self._block)[-keep:] if keep else []
        self._block = []
        self._index += 1
        return out
