"""Capture -> bounded queue -> encode + write on a worker thread, so capture never waits on the disk.

Drop policy: for a live source (a camera, or a file / synthetic source paced with --fps) a frame that
finds the queue full is dropped, counted and listed (`recorder_stats` metadata, final line) — never
silently. A non-live source (a video file read as fast as possible) has no real time to keep up with,
so capture waits for the writer instead and nothing is dropped.
"""

from __future__ import annotations

import os
import queue
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from data_schemas.errors import ScenevggtError

from .calibration import Calibration, CalibrationFile, guessed
from .encoding import ColorCodec, encode_frame
from .errors import SourceError
from .frames import CapturedFrame, SourceInfo
from .session import DEFAULT_FLUSH_INTERVAL_S, SessionWriter, stats_metadata
from .source import Source
from .status import StatusLine, human_bytes

DEFAULT_QUEUE_FRAMES = 64
_STOP = object()


def resolve_calibration(info: SourceInfo, calibration_file: CalibrationFile | None, width: int,
                        height: int) -> Calibration:
    """A file the user gives wins over the device's intrinsics; with neither, a marked guess."""
    if calibration_file is not None:
        return calibration_file.fit(width, height)
    if info.intrinsics is not None:
        intr = info.intrinsics
        if (intr.width, intr.height) != (width, height):
            intr = intr.scaled(width, height)
        return Calibration(intr, "device", "device")
    return guessed(width, height)


@dataclass
class RecordOptions:
    output: Path
    codec: ColorCodec = field(default_factory=ColorCodec)
    calibration_file: CalibrationFile | None = None
    duration_s: float | None = None
    note: str = ""
    force: bool = False
    compression: str = "lz4"
    queue_frames: int = DEFAULT_QUEUE_FRAMES
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S
    start_time_ns: int | None = None
    status: bool = True


@dataclass
class RecordReport:
    path: Path
    frames: int
    depth_frames: int
    dropped: int
    data_duration_s: float
    wall_s: float
    end_reason: str
    size_bytes: int
    failure: str | None = None  # the source's error message when it failed mid-stream
    skipped: int | None = None  # live mode: frames the pipeline skipped

    def text(self) -> str:
        rate = self.frames / self.wall_s if self.wall_s > 0 else 0.0
        line = (f"recorded {self.frames} frames ({self.depth_frames} with depth), {self.dropped} dropped, "
                f"{self.data_duration_s:.2f} s of data in {self.wall_s:.2f} s ({rate:.1f} fps) -> {self.path} "
                f"({human_bytes(self.size_bytes)}); ended: {self.end_reason}")
        if self.dropped:
            line += (f"\nWARNING: {self.dropped} frames were dropped because the writer fell behind; their times "
                     f"are listed in the file's recorder_stats metadata")
        return line


class SessionRecorder:
    """Owns the queue, the worker thread and the session file. Feed it with `offer`, end with `finish`."""

    def __init__(self, info: SourceInfo, options: RecordOptions, status: StatusLine | None = None) -> None:
        self.info = info
        self.options = options
        self.session = SessionWriter(options.output, info=info, codec=options.codec, note=options.note,
                                     force=options.force, compression=options.compression,
                                     flush_interval_s=options.flush_interval_s, start_time_ns=options.start_time_ns)
        self.status = status or StatusLine(enabled=options.status)
        self.calibration: Calibration | None = None
        self.accepted = 0
        self.dropped_ns: list[int] = []
        self.error: BaseException | None = None
        self.skipped_count: Callable[[], int] | None = None  # live mode shows its skips on the status line
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, options.queue_frames))
        self._worker = threading.Thread(target=self._run_worker, name="recorder-writer", daemon=True)
        self._last_ns: int | None = None
        self._started = time.monotonic()
        self._worker.start()

    @property
    def failed(self) -> bool:
        return self.error is not None

    def _first_frame(self, frame: CapturedFrame) -> None:
        h, w = frame.rgb.shape[:2]
        self.calibration = resolve_calibration(self.info, self.options.calibration_file, w, h)

    def offer(self, frame: CapturedFrame, block: bool) -> int | None:
        """Queue a capture; returns its index in the session, or None when it was dropped."""
        if self.error is not None:
            return None
        if self._last_ns is not None and frame.timestamp_ns <= self._last_ns:
            raise SourceError(f"{self.info.device}: capture time went backwards ({frame.timestamp_ns} ns after "
                              f"{self._last_ns} ns)")
        h, w = frame.rgb.shape[:2]
        if self.calibration is None:
            self._first_frame(frame)
        elif (w, h) != (self.calibration.intrinsics.width, self.calibration.intrinsics.height):
            raise SourceError(f"{self.info.device}: resolution changed mid-stream to {w}x{h} (was "
                              f"{self.calibration.intrinsics.width}x{self.calibration.intrinsics.height})")
        self._last_ns = frame.timestamp_ns
        try:
            if block:
                while True:
                    try:
                        self._queue.put(frame, timeout=0.1)
                        break
                    except queue.Full:
                        if self.error is not None:
                            return None
            else:
                self._queue.put_nowait(frame)
        except queue.Full:
            self.dropped_ns.append(frame.timestamp_ns)
            return None
        index = self.accepted
        self.accepted += 1
        return index

    def _show(self, force: bool = False) -> None:
        s = self.session
        self.status.update(frames=self.accepted, dropped=len(self.dropped_ns), flushed=s.flushed_frames,
                           size_bytes=s.size_bytes(), force=force,
                           skipped=self.skipped_count() if self.skipped_count else None)

    def _run_worker(self) -> None:
        try:
            while True:
                try:
                    item = self._queue.get(timeout=0.1)
                except queue.Empty:
                    self.session.flush_if_due()
                    self._show()
                    continue
                if item is _STOP:
                    break
                encoded = encode_frame(item, self.options.codec)
                if self.session.frames == 0:
                    self.session.begin(encoded, self.calibration)
                self.session.write(encoded)
                self.session.flush_if_due()
                self._show()
        except BaseException as exc:  # disk full, encoder failure: stop capture, keep the .partial
            self.error = exc
            while True:  # unblock a capture thread waiting on a full queue
                try:
                    self._queue.get_nowait()
                except queue.Empty:
                    break

    def _discard_empty(self) -> None:
        """A session that holds no frame is worth nothing to `recover`: remove it, so the rerun is not refused."""
        s = self.session
        try:
            s._writer.abort()
        except OSError:
            pass
        try:
            os.unlink(s.partial_path)
        except FileNotFoundError:
            pass

    def abandon(self) -> None:
        """The capture side failed before `finish` (a calibration that does not fit the first frame, a second
        Ctrl-C): stop the writer thread; an empty session is removed, one with frames flushed and kept."""
        if self.error is None:
            self._queue.put(_STOP)
        self._worker.join()
        self.status.end()
        if self.session.frames == 0:
            self._discard_empty()
        elif self.error is None:
            try:
                self.session.flush_if_due(force=True)
            except OSError:
                pass

    def finish(self, end_reason: str, failure: str | None = None,
               extra_metadata: dict[str, dict[str, str]] | None = None) -> RecordReport:
        """Drain the queue, write the summary, rename into place. Raises if the file could not be finished
        (the .partial then stays for `scenevggt recover`)."""
        if self.error is None:
            self._queue.put(_STOP)
        self._worker.join()
        self._show(force=True)
        self.status.end()
        s = self.session
        if self.error is not None and s.frames == 0:
            self._discard_empty()
            raise ScenevggtError(f"{s.path}: recording could not start, writing failed "
                                 f"({type(self.error).__name__}: {self.error}); nothing written")
        if self.error is not None:
            raise ScenevggtError(f"{s.partial_path}: recording stopped, writing failed "
                                 f"({type(self.error).__name__}: {self.error}); what was flushed can be rescued "
                                 f"with `scenevggt recover {s.partial_path} -o {s.path}`")
        if s.frames == 0:
            self._discard_empty()
            raise SourceError(f"{self.info.device}: no frame was captured ({failure or end_reason}); nothing written")
        for name, values in (extra_metadata or {}).items():
            s.add_metadata(name, values)
        stats = stats_metadata(s.frames, s.depth_frames, self.dropped_ns, end_reason, s.first_ns, s.last_ns)
        s.close(stats)
        duration = (s.last_ns - s.first_ns) / 1e9 if s.frames > 1 else 0.0
        return RecordReport(s.path, s.frames, s.depth_frames, len(self.dropped_ns), duration,
                            time.monotonic() - self._started, end_reason, s.size_bytes(), failure)


class StopSignals:
    """SIGINT / SIGTERM set a flag instead of killing the process, so the file is finished properly; a
    second one raises KeyboardInterrupt (the .partial then stays for `recover`). Installed only from the
    main thread (Python's rule); restored on exit."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.name: str | None = None
        self._old: dict[int, object] = {}

    def _handler(self, signum, frame) -> None:
        if self.event.is_set():  # a second signal: the user will not wait for a clean finish
            raise KeyboardInterrupt
        self.name = signal.Signals(signum).name
        self.event.set()

    def __enter__(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def capture_loop(source: Source, signals: StopSignals, stop_event: threading.Event, duration_s: float | None,
                 failed: Callable[[], str | None], accept: Callable[[CapturedFrame], None]) -> tuple[str, str | None]:
    """Read `source` and hand each frame to `accept` until the stream ends, a stop is asked, `failed()`
    names a reason, --duration is reached (data time) or the source fails (SourceError, from the read or
    from `accept`). Closes the source. Returns (end reason, failure message or None)."""
    duration_ns = int(duration_s * 1e9) if duration_s else None
    first_ns = None
    try:
        while True:
            if stop_event.is_set() or signals.event.is_set():
                return f"stopped by {signals.name or 'request'}", None
            reason = failed()
            if reason is not None:
                return reason, None
            try:
                frame = source.read()
                if frame is None:
                    return "end of stream", None
                first_ns = frame.timestamp_ns if first_ns is None else first_ns
                if duration_ns is not None and frame.timestamp_ns - first_ns >= duration_ns:
                    return f"duration {duration_s:g} s reached", None
                accept(frame)
            except SourceError as exc:
                return "source failed", str(exc)
    finally:
        source.close()


def record(source: Source, options: RecordOptions, stop: threading.Event | None = None) -> RecordReport:
    """Record `source` until it ends, fails, --duration is reached, or a stop signal arrives."""
    with StopSignals() as signals:
        recorder = SessionRecorder(source.info, options)
        try:
            end_reason, failure = capture_loop(
                source, signals, stop or signals.event, options.duration_s,
                failed=lambda: "writer failed" if recorder.failed else None,
                accept=lambda frame: recorder.offer(frame, block=not source.info.live))
        except BaseException:
            recorder.abandon()
            raise
        report = recorder.finish(end_reason, failure)
    return report
