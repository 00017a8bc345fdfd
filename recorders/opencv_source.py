"""OpenCV capture: a camera index, a device path, a stream URL, or a video file.

Cameras and streams are stamped with a monotonic clock mapped once to Unix time, read right after
`grab()` (before decoding), which is the closest a generic driver lets us get to capture time.
Video files are stamped from the file's own frame times (CAP_PROP_POS_MSEC, else index / fps) plus a
fixed start time, so recording the same file twice gives the same bytes.
"""

from __future__ import annotations

import os
import re

import cv2
import numpy as np

from .clock import MonotonicClock
from .errors import SourceError
from .frames import CapturedFrame, SourceInfo
from .pacing import FixedRatePacer

_URL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*://")


def classify(spec: str) -> str:
    """"camera" (index), "device" (path like /dev/video0), "stream" (URL) or "video_file"."""
    if spec.isdigit():
        return "camera"
    if _URL.match(spec):
        return "stream"
    if spec.startswith("/dev/"):
        return "device"
    return "video_file"


class OpenCVSource:
    def __init__(self, spec: str, *, fps: float | None = None, start_time_ns: int = 0,
                 width: int | None = None, height: int | None = None) -> None:
        self.spec = spec
        kind = classify(spec)
        if kind == "video_file" and not os.path.isfile(spec):
            raise SourceError(f"{spec}: no such video file (SOURCE is a camera index, /dev/videoN, a URL or a file)")
        target = int(spec) if kind == "camera" else spec
        self._cap = cv2.VideoCapture(target)
        if not self._cap.isOpened():
            raise SourceError(f"{spec}: cannot open {kind.replace('_', ' ')} with OpenCV")
        live = kind != "video_file"
        if live:
            if width and height:
                self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
                self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            if fps:
                self._cap.set(cv2.CAP_PROP_FPS, fps)
        w = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self._file_fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        nominal = float(fps) if (fps and live) else self._file_fps
        self._kind = kind
        self._clock = MonotonicClock() if live else None
        self._pacer = FixedRatePacer(fps if not live else None)  # a file paced at --fps behaves like a live camera
        self._start_ns = int(start_time_ns)
        self._index = 0
        self._last_ms = -1.0
        device = os.path.basename(spec) if kind == "video_file" else spec
        self.info = SourceInfo(kind=kind, device=device, width=w, height=h, fps=nominal,
                               clock="file" if kind == "video_file" else "monotonic",
                               live=live or bool(fps),
                               extra={"backend": self._cap.getBackendName()})

    def _file_stamp_ns(self) -> int:
        ms = float(self._cap.get(cv2.CAP_PROP_POS_MSEC))
        if not ms > self._last_ms:  # container without frame times: fall back to index / fps
            if self._file_fps <= 0:
                raise SourceError(f"{self.spec}: the file has neither frame times nor a frame rate")
            ms = self._index * 1000.0 / self._file_fps
            if not ms > self._last_ms:
                ms = self._last_ms + 1e-6
        self._last_ms = ms
        return self._start_ns + int(round(ms * 1e6))

    def read(self) -> CapturedFrame | None:
        self._pacer.wait()
        if not self._cap.grab():
            if self._kind == "video_file":
                return None
            raise SourceError(f"{self.spec}: the {self._kind} stopped delivering frames (disconnected?)")
        t = self._clock.now_ns() if self._clock is not None else self._file_stamp_ns()
        ok, bgr = self._cap.retrieve()
        if not ok or bgr is None:
            if self._kind == "video_file":
                raise SourceError(f"{self.spec}: frame {self._index} does not decode (corrupt video?)")
            raise SourceError(f"{self.spec}: frame {self._index} could not be retrieved from the {self._kind}")
        self._index += 1
        if bgr.ndim == 2:
            rgb = cv2.cvtColor(bgr, cv2.COLOR_GRAY2RGB)
        else:
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        return CapturedFrame(timestamp_ns=t, rgb=np.ascontiguousarray(rgb))

    def close(self) -> None:
        self._cap.release()
