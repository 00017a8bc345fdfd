"""`--with-input`: copy the colour images (+ calibration) into the output so Foxglove shows them beside
the trajectory. The compressed bytes are copied as they are; frame id and stamp follow our tree."""

from __future__ import annotations

from collections import deque
from typing import Any

from data_schemas import topics as T
from data_schemas.errors import ContractError
from data_schemas.messages import calibration, compressed_image
from data_schemas.reader import McapFile
from data_schemas.records import Frame


class InputCopier:
    """Holds the copies of frames fed but not yet written; `write_until(t)` releases them in time order."""

    def __init__(self, file: McapFile, first_ns: int, last_ns: int) -> None:
        self._file = file
        self._messages = iter(file.messages([T.COLOR_IMAGE], start_ns=first_ns, end_ns=last_ns))
        self._pending: deque[tuple[int, list[tuple[str, Any]]]] = deque()
        self._last_intrinsics = None

    def take(self, frame: Frame) -> None:
        t = int(frame.timestamp_ns)
        for msg in self._messages:
            if msg.log_time_ns == t:
                out = []
                if frame.intrinsics != self._last_intrinsics:
                    out.append((T.COLOR_CALIBRATION, calibration(t, T.CAMERA_FRAME, frame.intrinsics)))
                    self._last_intrinsics = frame.intrinsics
                out.append((T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, msg.message.data,
                                                            msg.message.format)))
                self._pending.append((t, out))
                return
            if msg.log_time_ns > t:
                break
        raise ContractError(f"{self._file.path}: colour message at t={t} ns not found for --with-input")

    def write_until(self, writer: Any, t_ns: int | None) -> None:
        """Write every pending copy with time <= t_ns (None = all)."""
        while self._pending and (t_ns is None or self._pending[0][0] <= t_ns):
            t, messages = self._pending.popleft()
            for topic, message in messages:
                writer.write(topic, message, t)
