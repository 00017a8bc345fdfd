"""One interface for every capture source, and the SOURCE string the CLI takes.

SOURCE forms: `0` (camera index), `/dev/video2` (device path), `rtsp://...` / `http://...` (stream URL),
`clip.mp4` (video file), `realsense` or `realsense:SERIAL` (RGB-D camera via pyrealsense2),
`synthetic` or `synthetic:WxH` (generated pattern + depth; tests and benchmarks).
"""

from __future__ import annotations

from typing import Protocol

from .frames import CapturedFrame, SourceInfo


class Source(Protocol):
    """`read()` blocks until the next frame; returns None at a clean end of stream (a file ran out) and
    raises `SourceError` when the source fails (device unplugged, stream lost)."""

    info: SourceInfo

    def read(self) -> CapturedFrame | None: ...

    def close(self) -> None: ...


def open_source(spec: str, *, fps: float | None = None, start_time_ns: int = 0,
                width: int | None = None, height: int | None = None) -> Source:
    """Open SOURCE. `fps`: requested rate for cameras, real-time pacing for files and synthetic sources.
    `start_time_ns`: Unix time given to a video file's first frame (file stamps are deterministic)."""
    text = str(spec)
    if text == "realsense" or text.startswith("realsense:"):
        from .realsense_source import RealSenseSource

        serial = text.partition(":")[2] or None
        return RealSenseSource(serial=serial, width=width or 640, height=height or 480, fps=int(fps or 30))
    if text == "synthetic" or text.startswith("synthetic:"):
        from .synthetic_source import SyntheticSource, parse_synthetic_spec

        w, h = parse_synthetic_spec(text)
        return SyntheticSource(w, h, fps=fps, start_time_ns=start_time_ns)
    from .opencv_source import OpenCVSource

    return OpenCVSource(text, fps=fps, start_time_ns=start_time_ns, width=width, height=height)
