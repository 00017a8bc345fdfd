"""The session file a recorder writes: crash-safe, flushed at least every second, renamed when finished.

Crash safety: while recording, everything goes to `SESSION.mcap.partial` (a predictable path, not a
hidden temporary file). Each flush closes the open chunk and hands it to the OS, so a killed recorder
(kill -9, power loss after the OS wrote back) leaves a `.partial` holding every chunk up to the last
flush; `scenevggt recover SESSION.mcap.partial -o SESSION.mcap` turns it into an indexed file. A clean
finish (end of stream, --duration, Ctrl-C, SIGTERM, a failing source) writes the summary and renames
the `.partial` to `SESSION.mcap`.

Metadata: `recording` (the contract's keys) and `recorder` (device, resolution, fps, calibration source,
operator note) are written with the first frame, so a recovered file keeps them; `recorder_stats`
(frames written, frames dropped and when) is written on a clean finish.
"""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path

from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.messages import DEPTH_MILLIMETRES, calibration
from data_schemas.writer import McapWriter

from .calibration import Calibration
from .encoding import ColorCodec, EncodedFrame
from .frames import SourceInfo

RECORDER_VERSION = "1"
PARTIAL_SUFFIX = ".partial"
DEFAULT_FLUSH_INTERVAL_S = 0.5  # half the promised bound: a slow write still flushes within a second
MAX_LISTED_DROPS = 10_000


def partial_path_for(path: str | os.PathLike) -> Path:
    """Where a recording to `path` lives until it finishes: `path` + '.partial'."""
    return Path(str(path) + PARTIAL_SUFFIX)


def _public_name(device: str) -> str:
    """No credentials from a stream URL in the metadata."""
    return re.sub(r"(://)[^/@]*@", r"\1", device)


class SessionWriter:
    """Not thread-safe: one writer thread owns it."""

    def __init__(self, path: str | os.PathLike, *, info: SourceInfo, codec: ColorCodec, note: str = "",
                 force: bool = False, compression: str = "lz4",
                 flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S, start_time_ns: int | None = None) -> None:
        self.path = Path(path)
        self.partial_path = partial_path_for(self.path)
        self.info = info
        self.codec = codec
        self.note = note
        self.flush_interval_s = float(flush_interval_s)
        self.start_time_ns = start_time_ns
        self._writer = McapWriter(self.path, {}, metadata_name=T.RECORDER_STATS_METADATA, force=force,
                                  compression=compression, work_path=self.partial_path,
                                  channel_metadata={})
        self.calibration: Calibration | None = None
        self.frames = 0
        self.depth_frames = 0
        self.flushed_frames = 0
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.depth_encoding = ""
        self._last_flush = time.monotonic()
        self._dirty = False

    # --- metadata ---------------------------------------------------------------------------------------
    def _recording_metadata(self, first: EncodedFrame) -> dict[str, str]:
        has_depth = first.depth is not None
        depth_units = (M.DEPTH_UNITS_NONE if not has_depth else
                       M.DEPTH_UNITS_MILLIMETRES if self.depth_encoding == DEPTH_MILLIMETRES else M.DEPTH_UNITS_METRES)
        notes = [n for n in (self.note, self.calibration.note) if n]
        values = {
            M.SOURCE_FORMAT: "live", M.DATASET: "recording", M.SEQUENCE: self.path.stem,
            M.SOURCE_NAME: _public_name(self.info.device), M.CONVERTER: "recorders",
            M.CONVERTER_VERSION: RECORDER_VERSION, M.DEPTH_UNITS: depth_units, M.DEPTH_ENCODING: self.depth_encoding,
            M.CAMERA_MODEL: self.calibration.camera_model, M.DISTORTION_MODEL: self.calibration.intrinsics.distortion_model,
            M.HAS_GROUNDTRUTH: False, M.HAS_IMU: False,
            M.TIME_SOURCE: M.TIME_SOURCE_SYNTHESISED if self.info.kind == "synthetic" else M.TIME_SOURCE_RECORDED,
        }
        if has_depth:
            values[M.DEPTH_INVALID] = "0"
            values[M.DEPTH_REGISTERED] = self.info.depth_registered
        if self.info.clock == "file":
            values[M.TIME_SYNTHESIS] = (f"{'frame index / fps' if self.info.kind == 'synthetic' else 'video frame times'}"
                                        f" + start time {self.start_time_ns or 0} ns")
        if notes:
            values[M.NOTES] = "; ".join(notes)
        return M.recording_metadata(**values)

    def _recorder_metadata(self) -> dict[str, str]:
        intr = self.calibration.intrinsics
        out = {"device": _public_name(self.info.device), "source_kind": self.info.kind,
               "width": str(intr.width), "height": str(intr.height), "fps": repr(float(self.info.fps)),
               "clock": self.info.clock, "color_codec": self.codec.describe(), "depth_encoding": self.depth_encoding,
               "calibration_source": self.calibration.source, "calibration_guessed": str(
                   self.calibration.source == "guessed").lower(),
               "operator_note": self.note, "flush_interval_s": repr(self.flush_interval_s),
               "recorder_version": RECORDER_VERSION}
        if self.start_time_ns is not None and self.info.clock == "file":
            out["start_time_ns"] = str(self.start_time_ns)
        for k, v in sorted(self.info.extra.items()):
            out[f"source_{k}"] = str(v)
        return out

    # --- data -------------------------------------------------------------------------------------------
    def begin(self, first: EncodedFrame, calib: Calibration) -> None:
        """Metadata and calibration, stamped with the first frame's time, ahead of any image."""
        self.calibration = calib
        if first.depth is not None:
            self.depth_encoding = first.depth.encoding
        self._writer.add_metadata(T.RECORDING_METADATA, self._recording_metadata(first))
        self._writer.add_metadata(T.RECORDER_METADATA, self._recorder_metadata())
        t = first.timestamp_ns
        self._writer.write(T.COLOR_CALIBRATION, calibration(t, T.CAMERA_FRAME, calib.intrinsics), t)
        if first.depth is not None:
            # aligned depth shares the colour camera's pixel grid, hence its intrinsics and frame id
            self._writer.write(T.DEPTH_CALIBRATION, calibration(t, T.CAMERA_FRAME, calib.intrinsics), t)

    def write(self, frame: EncodedFrame) -> None:
        self._writer.write(T.COLOR_IMAGE, frame.color, frame.timestamp_ns)
        if frame.depth is not None:
            self._writer.write(T.DEPTH_IMAGE, frame.depth, frame.depth_timestamp_ns)
            self.depth_frames += 1
        self.frames += 1
        if self.first_ns is None:
            self.first_ns = frame.timestamp_ns
        self.last_ns = frame.timestamp_ns
        self._dirty = True

    def flush_if_due(self, force: bool = False) -> bool:
        now = time.monotonic()
        if self._dirty and (force or now - self._last_flush >= self.flush_interval_s):
            self._writer.flush()
            self._last_flush = now
            self._dirty = False
            self.flushed_frames = self.frames
            return True
        return False

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, values)

    def size_bytes(self) -> int:
        for p in (self.partial_path, self.path):
            try:
                return os.path.getsize(p)
            except OSError:
                continue
        return 0

    def close(self, stats: dict[str, str]) -> None:
        """Summary, `recorder_stats`, rename into place. On failure the .partial stays for `recover`."""
        self._writer.metadata = {str(k): str(v) for k, v in stats.items()}
        self._writer.close()


def stats_metadata(frames: int, depth_frames: int, dropped_ns: list[int], end_reason: str,
                   first_ns: int | None, last_ns: int | None, extra: dict[str, str] | None = None) -> dict[str, str]:
    out = {"frames": str(frames), "depth_frames": str(depth_frames), "dropped_frames": str(len(dropped_ns)),
           "dropped_timestamps_ns": json.dumps(dropped_ns[:MAX_LISTED_DROPS]),
           "dropped_list_truncated": str(len(dropped_ns) > MAX_LISTED_DROPS).lower(), "end_reason": end_reason,
           "first_ns": str(first_ns if first_ns is not None else ""), "last_ns": str(last_ns if last_ns is not None else "")}
    out.update(extra or {})
    return out
