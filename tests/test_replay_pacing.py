"""Pacing (one Pacer for replay and recorders): absolute deadlines (no drift), loose real-time bounds."""

from __future__ import annotations

import pytest

from replay_testkit import make_input, replay_to
from recorders.pacing import FixedRatePacer, Pacer


class FakeClock:
    """Sleep overshoots by 2 ms every time: cumulative sleeping would drift by 2 ms per frame."""

    def __init__(self) -> None:
        self.now = 1_000_000

    def clock(self) -> int:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += int(seconds * 1e9) + 2_000_000


def test_deadlines_are_absolute_so_overshoot_never_accumulates():
    fake = FakeClock()
    pacer = Pacer(1.0, clock=fake.clock, sleep=fake.sleep, spin_ns=0)
    start = fake.now
    late = [pacer.wait(i * 10_000_000) for i in range(200)]  # 100 Hz data for 2 s
    # every frame is at most one overshoot late; frame 199 is due 1.99 s after the start, not 1.99 s + 200 * 2 ms
    assert max(late) <= 2_000_000
    assert fake.now - start <= 1_990_000_000 + 2_000_000


def test_fixed_rate_sources_are_released_at_k_over_fps_without_drift():
    fake = FakeClock()
    pacer = FixedRatePacer(25.0, clock=fake.clock, sleep=fake.sleep, spin_ns=0)
    start = fake.now
    released = []
    for _ in range(100):
        pacer.wait()
        released.append(fake.now - start)
    assert released[0] == 0
    for k, t in enumerate(released):  # frame k at k * 40 ms, at most one 2 ms overshoot late
        assert k * 40_000_000 <= t <= k * 40_000_000 + 2_000_000
    unpaced = FixedRatePacer(None, clock=fake.clock, sleep=lambda s: pytest.fail("no fps must not sleep"))
    for _ in range(3):
        unpaced.wait()


def test_rate_scales_the_schedule_and_zero_does_not_wait():
    fake = FakeClock()
    pacer = Pacer(4.0, clock=fake.clock, sleep=fake.sleep, spin_ns=0)
    pacer.wait(0)
    assert pacer.scheduled(4_000_000_000) - pacer.scheduled(0) == 1_000_000_000
    free = Pacer(0.0, clock=fake.clock, sleep=lambda s: pytest.fail("rate 0 must not sleep"))
    assert [free.wait(t) for t in (0, 10**9, 10**10)] == [0, 0, 0]
    with pytest.raises(ValueError):
        Pacer(-1.0)


def test_a_late_frame_does_not_shift_later_deadlines():
    fake = FakeClock()
    pacer = Pacer(1.0, clock=fake.clock, sleep=fake.sleep, spin_ns=0)
    pacer.wait(0)
    fake.now += 500_000_000  # the pipeline took 0.5 s on frame 0
    assert pacer.wait(100_000_000) == 400_000_000  # frame 1 (due at 0.1 s) goes at once, 0.4 s late
    before = fake.now
    assert pacer.wait(900_000_000) <= 2_000_000  # frame 2 still due at 0.9 s after the start
    assert fake.now - before >= 390_000_000


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_replay_at_rate_takes_about_the_recorded_time(tmp_path, rate):
    rec = make_input(tmp_path / "in.mcap", frames=10, period_ns=40_000_000)  # 0.36 s of data
    summary = replay_to(rec, tmp_path / "out.mcap", rate=rate)  # wall_s: the frame loop, not the imports
    span = 0.36 / rate
    assert summary.wall_s >= span - 0.005
    assert summary.wall_s < span + 1.0  # loose: a shared CI machine
    assert len(summary.lateness_ns) == 10 and min(summary.lateness_ns) >= 0
