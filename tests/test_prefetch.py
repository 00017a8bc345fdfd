"""Frames decoded ahead on a second thread: same items in the same order, bounded look-ahead, errors raised
where their item would have come, and an early stop ends the producer."""

from __future__ import annotations

import threading
import time

import pytest

from scenevggt.replay.prefetch import prefetched


def test_same_items_in_order_for_every_depth():
    for depth in (0, 1, 3, 50):
        assert list(prefetched(iter(range(200)), depth)) == list(range(200))


def test_look_ahead_is_bounded():
    produced = []

    def source():
        for i in range(100):
            produced.append(i)
            yield i

    it = prefetched(source(), depth=3)
    assert next(it) == 0
    time.sleep(0.3)  # the producer runs ahead until the queue is full, then waits
    assert len(produced) <= 1 + 3 + 1  # the item taken, the queue, the one waiting to be put
    assert list(it) == list(range(1, 100))


def test_the_producers_error_comes_after_the_items_before_it():
    def source():
        yield 1
        yield 2
        raise ValueError("frame 3: broken PNG")

    got = []
    with pytest.raises(ValueError, match="frame 3"):
        for item in prefetched(source()):
            got.append(item)
    assert got == [1, 2]


def test_stopping_early_ends_the_producer_thread():
    def endless():
        i = 0
        while True:
            yield i
            i += 1

    before = threading.active_count()
    it = prefetched(endless(), depth=2)
    assert [next(it) for _ in range(5)] == [0, 1, 2, 3, 4]
    it.close()
    assert threading.active_count() == before
