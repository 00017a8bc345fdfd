"""Ultralytics instance segmentation (the paper uses YOLOv9e-seg on COCO).

Ultralytics is an optional extra under AGPL-3.0: it is imported only when this segmenter is built, and
nothing of it is vendored. Weights come from a local path; a bare name (e.g. "yolov9e-seg.pt") lets
Ultralytics download it when online.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from data_schemas.records import Frame
from scenevggt.errors import CheckpointError, ConfigError

from .config import SemanticsConfig
from .letterbox import unletterbox_masks
from .masks import InstanceMask


def _import_yolo() -> Any:  # ultralytics' YOLO class (the package is untyped)
    try:
        from ultralytics import YOLO
    except ImportError:
        raise ConfigError("segmenter 'yolo' needs the optional extra: pip install 'scenevggt[yolo]' "
                          "(ultralytics, AGPL-3.0)") from None
    return YOLO


class YoloSegmenter:
    name = "yolo"

    def __init__(self, config: SemanticsConfig, model: Any = None) -> None:
        self.config = config
        if model is None:
            weights = config.yolo_weights
            looks_like_path = ("/" in weights) or ("\\" in weights) or Path(weights).exists()
            if looks_like_path and not Path(weights).is_file():
                raise CheckpointError(f"{weights}: YOLO weights file not found")
            try:
                model = _import_yolo()(weights)
            except (ConfigError, CheckpointError):
                raise
            except Exception as exc:  # ultralytics raises many types for a bad or absent file
                raise CheckpointError(f"{weights}: cannot load YOLO weights ({exc})") from None
        self.model = model
        self.names = dict(getattr(model, "names", {}) or {})
        self.classes = set(config.classes) if config.classes else None

    def segment(self, frame: Frame) -> list[InstanceMask]:
        bgr = np.ascontiguousarray(frame.rgb[..., ::-1])  # Ultralytics treats arrays as BGR
        kwargs: dict[str, Any] = dict(conf=self.config.yolo_conf, iou=self.config.yolo_iou, imgsz=self.config.yolo_imgsz,
                      half=self.config.yolo_half, verbose=False, retina_masks=False)
        if self.config.yolo_device is not None:
            kwargs["device"] = self.config.yolo_device
        result = self.model.predict(bgr, **kwargs)[0]
        return masks_from_result(result, frame.rgb.shape[:2], self.names, self.classes)


def _numpy(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().float().cpu().numpy()
    return np.asarray(x)


def masks_from_result(result: Any, image_hw: tuple[int, int], names: dict[int, str],
                      classes: set[str] | None = None) -> list[InstanceMask]:
    """Convert one Ultralytics `Results` (masks at network resolution) to masks at the image's resolution."""
    if result.masks is None or result.boxes is None:
        return []
    data = _numpy(result.masks.data)
    cls = _numpy(result.boxes.cls).astype(int)
    conf = _numpy(result.boxes.conf).astype(float)
    names = names or dict(getattr(result, "names", {}) or {})
    masks = unletterbox_masks(data, image_hw) if data.shape[1:] != tuple(image_hw) else data > 0.5
    out = []
    for m, c, s in zip(masks, cls, conf):
        name = names.get(int(c), str(int(c)))
        if classes is not None and name not in classes:
            continue
        if m.any():
            out.append(InstanceMask(m, name, float(s)))
    return out
