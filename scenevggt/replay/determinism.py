"""Fix every source of run-to-run variation the config controls, before the pipeline is built."""

from __future__ import annotations

import os
import random
import sys

import numpy as np

from scenevggt.config import PipelineConfig


def apply_determinism(config: PipelineConfig) -> None:
    """Seeds (python, numpy, torch), torch deterministic algorithms, thread counts."""
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")  # cuBLAS needs it for deterministic GEMMs
    random.seed(config.seed)
    np.random.seed(config.seed)
    try:
        import cv2

        cv2.setNumThreads(config.threads)
        cv2.setRNGSeed(config.seed)
    except ImportError:  # pragma: no cover - opencv is a core dependency
        pass
    if not _uses_torch(config) and "torch" not in sys.modules:
        return  # importing torch costs seconds of start-up that the CPU rgbd path never uses
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a core dependency
        return
    torch.manual_seed(config.seed)
    torch.use_deterministic_algorithms(True, warn_only=True)
    torch.set_num_threads(config.threads)
    if hasattr(torch.backends, "cudnn"):
        torch.backends.cudnn.benchmark = False
        torch.backends.cudnn.deterministic = True


def _uses_torch(config: PipelineConfig) -> bool:
    """The VGGT backends and the YOLO segmenter run on torch; the rgbd backend with recorded masks does not."""
    return config.geometry.backend != "rgbd" or config.semantics.segmenter == "yolo"
