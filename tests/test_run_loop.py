"""The one pipeline loop (recorders/run_loop.py) that replay, live mode, replay of a live session and scoring run."""

from __future__ import annotations

import pytest

from recorders.run_loop import drive


class Recording:
    """A pipeline that returns a block result every `every` frames and one at `finish`, logging every call."""

    def __init__(self, log: list, every: int = 2, last: bool = True) -> None:
        self.log, self.every, self.last, self.n = log, every, last, 0

    def push(self, frame):
        self.log.append(("push", frame))
        self.n += 1
        return f"block{self.n // self.every}" if self.n % self.every == 0 else None

    def finish(self):
        self.log.append(("finish",))
        return "tail" if self.last else None


def test_push_pushed_emit_then_finish_in_order():
    log: list = []
    fed = drive(Recording(log), iter("abcde"), lambda r: log.append(("emit", r)),
                pushed=lambda f: log.append(("pushed", f)))
    assert fed == 5
    assert log == [("push", "a"), ("pushed", "a"), ("push", "b"), ("pushed", "b"), ("emit", "block1"),
                   ("push", "c"), ("pushed", "c"), ("push", "d"), ("pushed", "d"), ("emit", "block2"),
                   ("push", "e"), ("pushed", "e"), ("finish",), ("emit", "tail")]


def test_no_result_is_never_emitted():
    emitted: list = []
    assert drive(Recording([], every=10, last=False), range(3), emitted.append) == 3
    assert emitted == []


def test_a_stop_raised_by_the_frames_ends_the_run_before_finish():
    log: list = []

    def frames():
        yield 1
        yield 2
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        drive(Recording(log), frames(), lambda r: log.append(("emit", r)))
    assert log == [("push", 1), ("push", 2), ("emit", "block1")]
