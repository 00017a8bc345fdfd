"""Frames read ahead on a thread: every item, in order, each announced before it is handed on; bounded; errors
and early stops reach the right side."""

from __future__ import annotations

import threading
import time

import pytest

from data_schemas.read_ahead import ReadAhead


def test_every_item_in_order_announced_on_the_reader_thread_before_it_is_handed_on():
    announced: list[int] = []
    threads: set[threading.Thread] = set()

    def announce(item: int) -> None:
        announced.append(item)
        threads.add(threading.current_thread())

    seen = []
    for item in ReadAhead(range(50), 4, announce):
        assert item in announced  # announced before the consumer gets it
        seen.append(item)
    assert seen == list(range(50)) and announced == list(range(50))
    assert threads and threading.main_thread() not in threads


def test_the_reader_stays_at_most_ahead_items_in_front():
    read: list[int] = []

    def source():
        for i in range(100):
            read.append(i)
            yield i

    reader = iter(ReadAhead(source(), 3))
    assert next(reader) == 0
    deadline = time.monotonic() + 10.0
    while len(read) < 5 and time.monotonic() < deadline:  # the reader fills the queue and then waits
        time.sleep(0.01)
    time.sleep(0.1)
    # consumed 1; queued 3; one more read and waiting to be queued
    assert len(read) == 1 + 3 + 1, read
    assert list(reader) == list(range(1, 100))


def test_an_error_in_the_source_is_raised_in_the_consumer_after_the_items_before_it():
    def source():
        yield 1
        yield 2
        raise ValueError("frame 3: corrupt image")

    seen = []
    with pytest.raises(ValueError, match="frame 3: corrupt image"):
        for item in ReadAhead(source(), 2):
            seen.append(item)
    assert seen == [1, 2]


def test_an_error_in_announce_is_raised_in_the_consumer():
    def announce(item: int) -> None:
        if item == 2:
            raise RuntimeError("backend refused frame 2")

    with pytest.raises(RuntimeError, match="backend refused frame 2"):
        list(ReadAhead(range(5), 2, announce))


def test_stopping_early_ends_the_reader_thread_and_closes_the_source():
    closed = threading.Event()

    def source():
        try:
            for i in range(10_000):
                yield i
        finally:
            closed.set()

    ahead = ReadAhead(source(), 2)
    for item in ahead:
        if item == 5:
            break
    ahead.close()
    assert closed.wait(5)
    assert not ahead._thread.is_alive()


def test_ahead_must_be_positive_and_iteration_happens_once():
    with pytest.raises(ValueError, match="ahead must be >= 1"):
        ReadAhead([1], 0)
    once = ReadAhead([1, 2], 1)
    assert list(once) == [1, 2]
    with pytest.raises(RuntimeError, match="iterated once"):
        list(once)


def test_drivers_announce_only_to_a_pipeline_that_takes_it_a_block_in_front_and_close_it_however_they_end():
    from types import SimpleNamespace

    from recorders.run_loop import DEFAULT_READ_AHEAD, announced

    frames = [1, 2, 3]
    closed: list[str] = []
    with announced(SimpleNamespace(close=lambda: closed.append("plain")), frames) as got:
        assert got is frames  # no prefetch: the frames themselves
    assert closed == ["plain"]
    heard: list[int] = []
    blocky = SimpleNamespace(prefetch=heard.append, config=SimpleNamespace(geometry=SimpleNamespace(block_size=7)))
    with announced(blocky, frames) as got:
        assert isinstance(got, ReadAhead) and got._queue.maxsize == 7
        assert list(got) == frames and heard == frames
    with announced(SimpleNamespace(prefetch=heard.append), frames) as got:
        assert isinstance(got, ReadAhead) and got._queue.maxsize == DEFAULT_READ_AHEAD
    with announced(SimpleNamespace(prefetch=heard.append), frames, 0) as got:
        assert got is frames  # 0: not read ahead (paced replay)
    stopping = SimpleNamespace(prefetch=heard.append, close=lambda: closed.append("stopped"))
    with pytest.raises(KeyboardInterrupt):
        with announced(stopping, range(1000)) as got:
            next(iter(got))
            raise KeyboardInterrupt
    assert closed == ["plain", "stopped"] and not got._thread.is_alive()
