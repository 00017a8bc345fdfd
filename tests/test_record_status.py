"""The recorder's status line never says 0.0 fps for a run that is recording (or has just recorded) frames."""

from __future__ import annotations

import io

from recorders import status as status_module
from recorders.status import StatusLine


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_rate_is_recent_while_frames_come_and_the_average_once_they_stop(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(status_module.time, "monotonic", clock)
    out = io.StringIO()
    line = StatusLine(out, interval_s=0.0)
    line.update(frames=0, dropped=0, flushed=0, size_bytes=0)
    assert "--- fps" in out.getvalue()  # one sample: no rate yet, not "0.0"
    for k in range(1, 31):  # 30 frames at 60 fps
        clock.now += 1 / 60
        line.update(frames=k, dropped=0, flushed=0, size_bytes=0)
    assert out.getvalue().splitlines()[-1].split()[3:5] == ["60.0", "fps"]
    for _ in range(40):  # the source is done; the writer drains for 0.5 s
        clock.now += 0.0125
        line.update(frames=30, dropped=0, flushed=0, size_bytes=0)
    last = out.getvalue().splitlines()[-1].split()
    assert last[3:5] == ["30.0", "fps"]  # 30 frames in 1 s since the start, as the final report says
