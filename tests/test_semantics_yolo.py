"""YOLO segmenter without Ultralytics: the un-letterbox math on synthetic arrays, result conversion, errors."""

from __future__ import annotations

import sys

import cv2
import numpy as np
import pytest

from data_schemas.records import CameraIntrinsics, Frame
from scenevggt.errors import CheckpointError, ConfigError
from scenevggt.semantics.config import SemanticsConfig
from scenevggt.semantics.letterbox import content_window, unletterbox_masks
from scenevggt.semantics.yolo import YoloSegmenter, masks_from_result


def letterbox(mask: np.ndarray, imgsz: int = 640, stride: int = 32) -> np.ndarray:
    """Ultralytics' predict-time letterbox (auto = minimum rectangle), written from its documented math."""
    h, w = mask.shape
    r = min(imgsz / h, imgsz / w)
    nw, nh = max(round(w * r), 1), max(round(h * r), 1)
    dw, dh = (imgsz - nw) % stride / 2, (imgsz - nh) % stride / 2
    top, bottom, left, right = round(dh - 0.1), round(dh + 0.1), round(dw - 0.1), round(dw + 0.1)
    resized = cv2.resize(mask.astype(np.float32), (nw, nh), interpolation=cv2.INTER_LINEAR)
    return cv2.copyMakeBorder(resized, top, bottom, left, right, cv2.BORDER_CONSTANT, value=0.0)


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


@pytest.mark.parametrize("h,w", [(480, 640), (360, 640), (720, 1280), (640, 480), (500, 333)])
def test_unletterbox_restores_masks_on_any_aspect(h, w):
    mask = np.zeros((h, w), bool)
    mask[h // 5:h // 2, w // 3:(3 * w) // 4] = True
    net = letterbox(mask)
    back = unletterbox_masks(net[None], (h, w))[0]
    assert back.shape == (h, w)
    assert iou(back, mask) > 0.995  # measured 1.0; a one-row shift scores 0.986, the naive resize 0.935


def test_naive_resize_of_padded_masks_is_misaligned_on_16_9():
    h, w = 360, 640
    mask = np.zeros((h, w), bool)
    mask[20:80, 100:300] = True
    net = letterbox(mask)
    assert net.shape == (384, 640)  # 12 rows of padding above and below
    naive = cv2.resize(net, (w, h), interpolation=cv2.INTER_LINEAR) > 0.5  # what the authors' code does
    assert iou(naive, mask) < 0.9 < iou(unletterbox_masks(net[None], (h, w))[0], mask)


def test_content_window_values():
    win = content_window((640, 448), (500, 333))  # gain 1.28: 426 columns of content, 11 + 11 of padding
    assert (win.top, win.left, win.height, win.width) == (0, 11, 640, 426)
    win = content_window((384, 640), (360, 640))
    assert (win.top, win.left, win.height, win.width) == (12, 0, 360, 640)
    win = content_window((480, 640), (480, 640))
    assert (win.top, win.left, win.height, win.width) == (0, 0, 480, 640)
    assert unletterbox_masks(np.zeros((0, 384, 640)), (360, 640)).shape == (0, 360, 640)
    with pytest.raises(ValueError):
        unletterbox_masks(np.zeros((384, 640)), (360, 640))


class _Boxes:
    def __init__(self, cls, conf):
        import torch

        self.cls, self.conf = torch.tensor(cls, dtype=torch.float32), torch.tensor(conf)


class _Masks:
    def __init__(self, data):
        import torch

        self.data = torch.as_tensor(data, dtype=torch.uint8)


class _Result:
    def __init__(self, masks, cls, conf):
        self.masks = None if masks is None else _Masks(masks)
        self.boxes = None if masks is None else _Boxes(cls, conf)
        self.names = {0: "person", 56: "chair"}


class FakeModel:
    names = {0: "person", 56: "chair", 24: "backpack"}

    def __init__(self, result):
        self.result, self.calls = result, []

    def predict(self, image, **kwargs):
        self.calls.append((image, kwargs))
        return [self.result]


def test_result_conversion_classes_scores_and_filter():
    h, w = 360, 640
    a = np.zeros((h, w), bool)
    a[10:100, 10:100] = True
    b = np.zeros((h, w), bool)
    b[200:300, 300:500] = True
    data = np.stack([letterbox(a) > 0.5, letterbox(b) > 0.5])
    masks = masks_from_result(_Result(data, [56, 0], [0.9, 0.4]), (h, w), FakeModel.names)
    assert [(m.class_name, round(m.score, 2)) for m in masks] == [("chair", 0.9), ("person", 0.4)]
    assert iou(masks[0].mask, a) > 0.95 and iou(masks[1].mask, b) > 0.95
    only = masks_from_result(_Result(data, [56, 0], [0.9, 0.4]), (h, w), FakeModel.names, {"person"})
    assert [m.class_name for m in only] == ["person"]
    assert masks_from_result(_Result(None, [], []), (h, w), FakeModel.names) == []


def test_segmenter_passes_bgr_and_settings_to_the_model():
    rgb = np.zeros((360, 640, 3), np.uint8)
    rgb[..., 0] = 255  # red
    model = FakeModel(_Result(None, [], []))
    seg = YoloSegmenter(SemanticsConfig(segmenter="yolo", yolo_conf=0.3, yolo_iou=0.5), model=model)
    frame = Frame(0, 0, rgb, CameraIntrinsics(640, 360, 500, 500, 319.5, 179.5))
    assert seg.segment(frame) == []
    image, kwargs = model.calls[0]
    assert image[0, 0].tolist() == [0, 0, 255]  # BGR
    assert kwargs["conf"] == 0.3 and kwargs["iou"] == 0.5 and kwargs["retina_masks"] is False


def test_missing_ultralytics_and_missing_weights_are_clear_errors(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # import fails as if not installed
    with pytest.raises(ConfigError, match="optional extra"):
        YoloSegmenter(SemanticsConfig(segmenter="yolo", yolo_weights="yolov9e-seg.pt"))
    with pytest.raises(CheckpointError, match="not found"):
        YoloSegmenter(SemanticsConfig(segmenter="yolo", yolo_weights=str(tmp_path / "none.pt")))
