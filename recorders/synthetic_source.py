"""A generated RGB-D source: exercises every recorder path (depth included) without hardware.

Frames cycle through a few pre-rendered images (or images you pass), so producing a frame costs almost
nothing and benchmarks measure the recorder, not the generator. Stamps are start + k / fps, like a
camera running at exactly `fps`; with `fps` given, frames are also released in real time.
"""

from __future__ import annotations

import re

import numpy as np

from .errors import SourceError
from .frames import CapturedFrame, SourceInfo
from .pacing import FixedRatePacer

DEFAULT_FPS = 30.0


def parse_synthetic_spec(text: str) -> tuple[int, int]:
    size = text.partition(":")[2]
    if not size:
        return 640, 480
    m = re.fullmatch(r"(\d+)x(\d+)", size)
    if not m:
        raise SourceError(f"{text}: expected synthetic or synthetic:WIDTHxHEIGHT")
    return int(m.group(1)), int(m.group(2))


def render_pattern(width: int, height: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """A moving gradient with blocks (compresses like a real scene, not like noise) and a depth ramp (mm)."""
    y, x = np.mgrid[0:height, 0:width]
    rgb = np.empty((height, width, 3), dtype=np.uint8)
    rgb[..., 0] = ((x + 7 * k) % 256).astype(np.uint8)
    rgb[..., 1] = ((y + 3 * k) % 256).astype(np.uint8)
    rgb[..., 2] = (((x // 40 + y // 40 + k) % 2) * 200).astype(np.uint8)
    depth = (800 + (x + y + 10 * k) % 3000).astype(np.uint16)
    depth[: height // 10, : width // 10] = 0  # an invalid patch, as real sensors have
    return rgb, depth


class SyntheticSource:
    def __init__(self, width: int = 640, height: int = 480, *, fps: float | None = None, start_time_ns: int = 0,
                 frames: int | None = None, depth: bool = True, fail_after: int | None = None,
                 images: list[tuple[np.ndarray, np.ndarray | None]] | None = None, variants: int = 8) -> None:
        """`frames`: stop cleanly after this many; `fail_after`: raise SourceError after this many (tests)."""
        self._images = images or [render_pattern(width, height, k) for k in range(variants)]
        height, width = self._images[0][0].shape[:2]
        self._depth = depth and self._images[0][1] is not None
        self._period_ns = int(round(1e9 / (fps or DEFAULT_FPS)))
        self._pacer = FixedRatePacer(fps)
        self._start = int(start_time_ns)
        self._limit = frames
        self._fail_after = fail_after
        self._k = 0
        self.info = SourceInfo(kind="synthetic", device=f"synthetic {width}x{height}", width=width, height=height,
                               fps=float(fps or DEFAULT_FPS), clock="file", live=bool(fps),
                               depth_registered=self._depth)

    def read(self) -> CapturedFrame | None:
        if self._limit is not None and self._k >= self._limit:
            return None
        if self._fail_after is not None and self._k >= self._fail_after:
            raise SourceError(f"{self.info.device}: device disappeared after {self._k} frames (simulated)")
        self._pacer.wait()
        rgb, depth = self._images[self._k % len(self._images)]
        t = self._start + self._k * self._period_ns
        self._k += 1
        return CapturedFrame(timestamp_ns=t, rgb=rgb, depth=depth if self._depth else None, depth_units_m=0.001,
                             depth_timestamp_ns=t if self._depth else None)

    def close(self) -> None:
        pass
