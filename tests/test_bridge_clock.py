"""The loop's clocks on a simulated wall clock: schedule, skipped slots, deadline misses, lockstep ticks."""

from __future__ import annotations

from collections import deque

import pytest

from rvhmpc.bridge.clock import LinkTimeout, LockstepClock, RealTimeClock, Tick, TimingStats


class _Wall:
    """A wall clock that only moves when the loop waits or works (deterministic)."""

    def __init__(self) -> None:
        self.t = 100.0
        self.waits: list[float] = []

    def __call__(self) -> float:
        return self.t

    def pump(self, timeout: float) -> None:
        self.waits.append(timeout)
        self.t += timeout


def test_ticks_follow_the_schedule_and_skip_missed_slots():
    wall = _Wall()
    clock = RealTimeClock(0.05, wall.pump, wall=wall)
    ticks = [clock.next_tick()]
    wall.t += 0.01  # a 10 ms step
    ticks.append(clock.next_tick())
    assert [t.k for t in ticks] == [0, 1] and ticks[1].t == pytest.approx(0.05) and ticks[1].lateness == 0.0
    wall.t += 0.17  # a 170 ms stall: slots 2, 3 and 4 are gone
    late = clock.next_tick()
    assert late.k == 4 and clock.skipped == 2
    assert late.lateness == pytest.approx(0.22 - 0.20)
    nxt = clock.next_tick()
    assert nxt.k == 5 and nxt.t == pytest.approx(0.25)
    wall.t += 1.0  # a long set-up pause before the loop proper starts: not counted as missed slots
    clock.start()
    assert clock.skipped == 0 and clock.next_tick().k == 25


def test_timing_stats_count_deadline_misses_against_the_scheduled_start():
    stats = TimingStats(period=0.05, deadline=0.05)
    r0 = stats.record(Tick(0, 0.0, wall=10.0, scheduled=10.0), end_wall=10.004, solve_time=0.003)
    r1 = stats.record(
        Tick(1, 0.05, wall=10.07, scheduled=10.05), end_wall=10.11, solve_time=0.01
    )  # late + long
    r2 = stats.record(Tick(2, 0.10, wall=10.10, scheduled=10.10), end_wall=10.149, solve_time=None)
    assert not r0["deadline_miss"] and r1["deadline_miss"] and not r2["deadline_miss"]
    assert (
        r0["period"] is None and r1["period"] == pytest.approx(0.07) and r2["period"] == pytest.approx(0.03)
    )
    s = stats.summary(skipped=1)
    assert s["deadline_misses"] == 1 and s["steps"] == 3 and s["skipped_slots"] == 1
    assert s["jitter"]["max"] == pytest.approx(0.02) and s["lateness"]["max"] == pytest.approx(0.02)
    assert s["solve_time"]["max"] == pytest.approx(0.01) and s["step_time"]["max"] == pytest.approx(0.049)


def test_lockstep_clock_takes_the_vehicle_time_and_echoes_it():
    ticks: deque = deque()
    feed = iter([[], [0.05], []])
    replies = []

    def pump(timeout):
        ticks.extend(next(feed, []))

    clock = LockstepClock(ticks, pump, replies.append, timeout=1.0)
    tick = clock.next_tick()
    assert tick.t == 0.05 and clock.now() == 0.05 and tick.lateness == 0.0
    assert clock.stamp(0.04) == 0.04 and clock.stamp(None) == 0.05 and clock.stamp(float("nan")) == 0.05
    clock.end_step(tick)
    assert replies == [0.05]
    short = LockstepClock(deque(), lambda timeout: None, replies.append, timeout=0.05)
    with pytest.raises(LinkTimeout, match="no lockstep tick"):
        short.next_tick()


def test_freeze_heap_exempts_live_objects_from_collection():
    import gc

    from rvhmpc.bridge.clock import freeze_heap

    before = gc.get_freeze_count()
    try:
        assert freeze_heap() >= 0.0
        assert gc.get_freeze_count() > before
    finally:
        gc.unfreeze()
