"""Decode `rgb.mp4` frame by frame with OpenCV (FFmpeg backend); one frame in memory at a time."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from data_schemas.errors import InputError


class VideoFrames:
    """Frames as BGR uint8 arrays, in file order. `fps`, `width`, `height` come from the container."""

    def __init__(self, path: Path) -> None:
        self.path = path
        if not path.is_file():
            raise InputError(f"{path}: missing (a Stray Scanner capture has rgb.mp4)")
        self._capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        if not self._capture.isOpened():
            raise InputError(f"{path}: cannot open the video (corrupt file or unsupported codec)")
        self.fps = float(self._capture.get(cv2.CAP_PROP_FPS) or 0.0)
        self.frame_count_hint = int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        ok, first = self._capture.read()
        if not ok or first is None:
            self._capture.release()
            raise InputError(f"{path}: the video has no decodable frame (corrupt or empty)")
        self._first: np.ndarray | None = first
        self.height, self.width = first.shape[:2]

    def __iter__(self) -> Iterator[np.ndarray]:
        if self._first is not None:
            frame, self._first = self._first, None
            yield frame
        while True:
            ok, frame = self._capture.read()
            if not ok or frame is None:
                return
            if frame.shape[:2] != (self.height, self.width):
                raise InputError(f"{self.path}: frame size changes mid-video ({frame.shape[1]}x{frame.shape[0]} "
                                 f"after {self.width}x{self.height})")
            yield frame

    def close(self) -> None:
        self._capture.release()
