"""Live mode: run the pipeline on a stream as it arrives (the paper's online setting), recording the raw
input at the same time, and make the run reproducible from the recording.

Skip policy "keep-newest": frames reach the pipeline through a one-frame slot. When a new frame arrives
while the pipeline is still busy and the slot already holds a waiting frame, the waiting (older) frame
is skipped and replaced by the new one — the pipeline always works on the most recent view and never
builds up latency. Skipped frames are still recorded; their capture times go into the session's `live`
metadata record, so `replay_with_skips(SESSION)` feeds the pipeline exactly the frames the live run
processed. Frames the recorder itself dropped (its queue was full) are neither recorded nor processed.
A non-live source (a video file read unpaced) never skips: capture waits for the pipeline.

The pipeline sees each frame as the session stores it (colour encoded then decoded, depth in its stored
units, intrinsics from the calibration message), i.e. exactly what a replay of SESSION.mcap reads.
This module only needs an object with `push(frame)` / `finish()` (the Pipeline protocol) and a callable
that writes a block result, so it does not depend on the pipeline package; both runs go through the
one pipeline loop, `run_loop.drive`.
"""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from data_schemas import topics as T
from data_schemas.errors import ContractError
from data_schemas.frames import FrameSource
from data_schemas.reader import McapFile

from .calibration import Calibration, CalibrationFile
from .encoding import ColorCodec, encode_frame, to_frame
from .frames import CapturedFrame
from .recorder import (RecordOptions, RecordReport, SessionRecorder, StopSignals, capture_loop,
                       resolve_calibration)
from .run_loop import announced, drive
from .source import Source
from .status import StatusLine

SKIP_POLICY = "keep-newest"
WriteResult = Callable[[Any], None]


class _NewestSlot:
    """One waiting frame at most; `put` returns the frame it displaced (skipped), `close` ends the stream
    after the waiting frame has been taken."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._item: tuple[int, CapturedFrame] | None = None
        self._closed = False

    def put(self, item: tuple[int, CapturedFrame], wait: bool, cancelled: Callable[[], bool]) -> tuple | None:
        with self._cond:
            if wait:
                while self._item is not None and not cancelled():
                    self._cond.wait(0.1)
            displaced, self._item = self._item, item
            self._cond.notify_all()
            return displaced

    def get(self) -> tuple[int, CapturedFrame] | None:
        with self._cond:
            while self._item is None and not self._closed:
                self._cond.wait(0.1)
            item, self._item = self._item, None
            self._cond.notify_all()
            return item

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()


@dataclass
class LiveReport:
    processed: int
    skipped_ns: list[int]
    results: int
    end_reason: str
    failure: str | None
    record: RecordReport | None
    wall_s: float
    skipped_indices: list[int] = field(default_factory=list)

    def text(self) -> str:
        rate = self.processed / self.wall_s if self.wall_s > 0 else 0.0
        line = (f"live: pipeline processed {self.processed} frames ({rate:.1f} fps), skipped {len(self.skipped_ns)} "
                f"(policy {SKIP_POLICY}), {self.results} block results; ended: {self.end_reason}")
        if self.record is not None:
            line += "\n" + self.record.text()
        return line


def live_metadata(processed: int, skipped_ns: list[int]) -> dict[str, str]:
    return {"skip_policy": SKIP_POLICY, "processed_frames": str(processed), "skipped_frames": str(len(skipped_ns)),
            "skipped_timestamps_ns": json.dumps(sorted(skipped_ns))}


class _PipelineWorker(threading.Thread):
    def __init__(self, pipeline, write_result: WriteResult, slot: _NewestSlot, codec: ColorCodec,
                 calibration: Callable[[], Calibration]) -> None:
        super().__init__(name="live-pipeline", daemon=True)
        self.pipeline, self.write_result, self.slot, self.codec = pipeline, write_result, slot, codec
        self.calibration = calibration
        self.processed = 0
        self.results = 0
        self.error: BaseException | None = None

    def _emit(self, result) -> None:
        self.write_result(result)
        self.results += 1

    def _pushed(self, _frame) -> None:
        self.processed += 1

    def _frames(self) -> Iterator:
        """The slot's frames as the session stores them, until the capture side closes it."""
        while True:
            item = self.slot.get()
            if item is None:
                return
            index, captured = item
            intr = self.calibration().intrinsics
            yield to_frame(encode_frame(captured, self.codec), index, intr,
                           intr if captured.depth is not None else None)

    def run(self) -> None:
        try:
            drive(self.pipeline, self._frames(), self._emit, pushed=self._pushed)
        except BaseException as exc:  # reported by run_live once the recording is safe
            self.error = exc


def run_live(source: Source, pipeline, write_result: WriteResult, *, record: RecordOptions | None = None,
             codec: ColorCodec | None = None, calibration_file: CalibrationFile | None = None,
             duration_s: float | None = None, stop: threading.Event | None = None,
             status: bool = True) -> LiveReport:
    """Capture on this thread, record on the recorder's worker, run the pipeline on a third thread."""
    codec = record.codec if record is not None else (codec or ColorCodec())
    calibration_file = record.calibration_file if record is not None else calibration_file
    duration_s = record.duration_s if record is not None and record.duration_s else duration_s
    started = time.monotonic()
    slot = _NewestSlot()
    calib: list[Calibration] = []
    skipped_ns: list[int] = []
    skipped_idx: list[int] = []
    with StopSignals() as signals:
        recorder = SessionRecorder(source.info, record, StatusLine(enabled=status)) if record is not None else None
        if recorder is not None:
            recorder.skipped_count = lambda: len(skipped_ns)
        worker = _PipelineWorker(pipeline, write_result, slot, codec, lambda: calib[0])
        worker.start()
        accepted = 0

        def failed() -> str | None:
            if worker.error is not None:
                return "pipeline failed"
            return "writer failed" if recorder is not None and recorder.failed else None

        def accept(frame: CapturedFrame) -> None:
            nonlocal accepted
            if recorder is not None:
                index = recorder.offer(frame, block=not source.info.live)
                if index is None:
                    return  # dropped by the recorder: not in the session, so not processed either
                if not calib:
                    calib.append(recorder.calibration)
            else:
                index = accepted
                if not calib:
                    h, w = frame.rgb.shape[:2]
                    calib.append(resolve_calibration(source.info, calibration_file, w, h))
            accepted += 1
            displaced = slot.put((index, frame), wait=not source.info.live,
                                 cancelled=lambda: worker.error is not None or not worker.is_alive())
            if displaced is not None:
                skipped_idx.append(displaced[0])
                skipped_ns.append(displaced[1].timestamp_ns)

        try:
            end_reason, failure = capture_loop(source, signals, stop or signals.event, duration_s, failed, accept)
        except BaseException:
            if recorder is not None:  # an empty session is removed, one with frames flushed for `recover`
                recorder.abandon()
            raise
        finally:
            slot.close()
            worker.join()
        record_report = None
        if recorder is not None:
            extra = {T.LIVE_METADATA: live_metadata(worker.processed, skipped_ns)}
            record_report = recorder.finish(end_reason, failure, extra_metadata=extra)
    if worker.error is not None:
        raise worker.error
    return LiveReport(worker.processed, skipped_ns, worker.results, end_reason, failure, record_report,
                      time.monotonic() - started, skipped_idx)


def read_skip_list(session: str | os.PathLike) -> set[int]:
    """Capture times (ns) of the frames a live run skipped, from the session's `live` metadata."""
    meta = McapFile(session).metadata()
    if T.LIVE_METADATA not in meta:
        raise ContractError(f"{session}: no '{T.LIVE_METADATA}' metadata: not a session recorded by `scenevggt live` "
                            f"(or it did not finish cleanly, so its skip list was never written)")
    try:
        return {int(t) for t in json.loads(meta[T.LIVE_METADATA]["skipped_timestamps_ns"])}
    except (KeyError, ValueError, TypeError) as exc:
        raise ContractError(f"{session}: malformed '{T.LIVE_METADATA}' metadata ({exc})") from None


def replay_with_skips(session: str | os.PathLike, pipeline, write_result: WriteResult,
                      skipped_ns: set[int] | None = None) -> int:
    """Feed the session's frames to the pipeline minus the ones the live run skipped; returns frames fed.
    With the same pipeline configuration this reproduces the live run's output."""
    skips = read_skip_list(session) if skipped_ns is None else set(skipped_ns)
    with announced(pipeline, (f for f in FrameSource(Path(session)) if f.timestamp_ns not in skips)) as frames:
        return drive(pipeline, frames, write_result)
