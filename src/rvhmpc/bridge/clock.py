"""The control loop's clock: real time against the wall clock with a deadline, or lockstep with the vehicle.

Real time (:class:`RealTimeClock`)
    Step k is scheduled at ``t0 + k dt`` on the monotonic clock. While waiting the clock keeps
    receiving (``pump``), so messages are stamped when they arrive. A step that starts more than a
    whole period late skips the missed slots (no burst of catch-up steps); each skipped slot counts.
    A step whose end is more than ``deadline`` after its *scheduled* start is a deadline miss.
Lockstep (:class:`LockstepClock`)
    The vehicle (the loopback stand-in) owns simulated time: it publishes its state, then a
    SYSTEM_TIME tick with ``time_boot_ms`` = its time, and waits until the bridge echoes that tick
    back after its step. Inputs are stamped with their own message times, so a run is deterministic
    whatever the wall-clock load. A missing tick for ``timeout`` wall seconds means the link is lost.

:class:`TimingStats` collects period jitter, lateness, step and solve times and deadline misses.
"""

from __future__ import annotations

import gc
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["LinkTimeout", "LockstepClock", "RealTimeClock", "Tick", "TimingStats", "freeze_heap"]

logger = logging.getLogger(__name__)

WAIT_RESOLUTION = 1e-6
"""[s] A step is not delayed for less than this (the OS cannot wait that precisely anyway)."""


def freeze_heap() -> float:
    """Collect garbage once, then exempt every live object from future collections (``gc.freeze``).

    After start-up (numba, scipy, the controller's offline data) the heap holds millions of objects;
    a full collection of them stops the loop for ~0.3 s, measured on the VM of the tests, which is six
    control periods of the last command held (enough to tip the vehicle past the supervisor's tilt
    limit). Frozen, they are never traversed again; collections then scan only what the loop allocates.

    Returns
    -------
    float  [s]
        Wall time of the collection.
    """
    t0 = time.perf_counter()
    gc.collect()
    gc.freeze()
    dt = time.perf_counter() - t0
    logger.debug("heap frozen: %d objects, collection %.0f ms", gc.get_freeze_count(), 1e3 * dt)
    return dt


class LinkTimeout(RuntimeError):
    """No lockstep tick from the vehicle within the timeout."""


@dataclass(frozen=True)
class Tick:
    """The start of one control step.

    Attributes
    ----------
    k : int
        Step index (slots skipped in real time are counted in it).
    t : float  [s]
        Control time on the bridge's clock.
    wall : float  [s]
        ``time.perf_counter()`` at the start of the step.
    scheduled : float  [s]
        ``time.perf_counter()`` value of the step's scheduled start (= ``wall`` in lockstep).
    """

    k: int
    t: float
    wall: float
    scheduled: float

    @property
    def lateness(self) -> float:
        """[s] How late the step started."""
        return self.wall - self.scheduled


class RealTimeClock:
    """Fixed-period schedule on the monotonic clock (module docstring).

    Parameters
    ----------
    period : float  [s]
    pump : callable
        ``pump(timeout)``: wait up to ``timeout`` [s] for input and process what arrived.
    wall : callable
        The monotonic wall clock [s] (``time.perf_counter``; replaceable in tests).
    """

    lockstep = False

    def __init__(
        self, period: float, pump: Callable[[float], None], wall: Callable[[], float] = time.perf_counter
    ) -> None:
        self.period = float(period)
        self.pump = pump
        self.wall = wall
        self._t0 = wall()
        self._k = 0
        self.skipped = 0

    def now(self) -> float:
        """[s] Time since the clock started."""
        return self.wall() - self._t0

    def stamp(self, message_time: float | None) -> float:
        """Arrival time of an input: now (the sender's clock is not trusted in real time)."""
        return self.now()

    def start(self) -> None:
        """Schedule the next step at the next slot from now (set-up time is not a run of missed slots)."""
        self._k = max(self._k, math.ceil(self.now() / self.period - 1e-9))
        self.skipped = 0

    def next_tick(self) -> Tick:
        """Wait for the next slot, receiving meanwhile, and start it."""
        target = self._k * self.period
        while (remaining := target - self.now()) > WAIT_RESOLUTION:
            self.pump(remaining)
        late = self.now() - target
        if late >= self.period:
            missed = int(late // self.period)
            self._k += missed
            self.skipped += missed
            target = self._k * self.period
        self.pump(0.0)
        wall = self.wall()
        tick = Tick(self._k, wall - self._t0, wall, self._t0 + target)
        self._k += 1
        return tick

    def end_step(self, tick: Tick) -> None:
        """Nothing to do in real time."""


class LockstepClock:
    """Simulated time driven by the vehicle's SYSTEM_TIME ticks (module docstring).

    Parameters
    ----------
    ticks : collections.deque of float
        Where the telemetry queues the ticks' times [s].
    pump : callable
        As for :class:`RealTimeClock`.
    reply : callable
        ``reply(t)``: echo the tick of time ``t`` [s] to the vehicle.
    timeout : float  [s, wall]
    """

    lockstep = True

    def __init__(
        self, ticks: Any, pump: Callable[[float], None], reply: Callable[[float], None], timeout: float
    ) -> None:
        self.ticks = ticks
        self.pump = pump
        self.reply = reply
        self.timeout = float(timeout)
        self._t = 0.0
        self._k = 0

    def now(self) -> float:
        """[s] Time of the latest tick."""
        return self._t

    def stamp(self, message_time: float | None) -> float:
        """An input's own time when it carries one (the vehicle's simulated clock), else the latest tick."""
        return self._t if message_time is None or not math.isfinite(message_time) else float(message_time)

    def next_tick(self) -> Tick:
        """Wait for the vehicle's next tick.

        Raises
        ------
        LinkTimeout
            No tick within ``timeout`` wall seconds.
        """
        deadline = time.perf_counter() + self.timeout
        while not self.ticks:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                raise LinkTimeout(f"no lockstep tick from the vehicle for {self.timeout:.1f} s")
            self.pump(min(remaining, 0.1))
        self._t = float(self.ticks.popleft())
        wall = time.perf_counter()
        tick = Tick(self._k, self._t, wall, wall)
        self._k += 1
        return tick

    def start(self) -> None:
        """Nothing to schedule: the vehicle's ticks are the schedule."""

    def end_step(self, tick: Tick) -> None:
        """Echo the tick: the vehicle may advance."""
        self.reply(tick.t)


def _stats(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"mean": None, "median": None, "p99": None, "max": None}
    a = np.asarray(values, dtype=float)
    return {
        "mean": float(a.mean()),
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


@dataclass
class TimingStats:
    """Per-step wall timings of the loop and their summary (all in seconds).

    Parameters
    ----------
    period : float  [s]
        Nominal control period.
    deadline : float  [s]
        A step ending later than this after its scheduled start is a miss.
    """

    period: float
    deadline: float
    periods: list[float] = field(default_factory=list)
    lateness: list[float] = field(default_factory=list)
    step_times: list[float] = field(default_factory=list)
    solve_times: list[float] = field(default_factory=list)
    misses: int = 0
    _last_wall: float | None = None

    def record(self, tick: Tick, end_wall: float, solve_time: float | None) -> dict[str, Any]:
        """Add one step; returns its timing record (the ``timing`` field of a flight-log step)."""
        period = None if self._last_wall is None else tick.wall - self._last_wall
        self._last_wall = tick.wall
        step_time = end_wall - tick.wall
        miss = (end_wall - tick.scheduled) > self.deadline
        self.misses += int(miss)
        if period is not None:
            self.periods.append(period)
        self.lateness.append(tick.lateness)
        self.step_times.append(step_time)
        if solve_time is not None:
            self.solve_times.append(solve_time)
        return {
            "period": period,
            "lateness": tick.lateness,
            "step_time": step_time,
            "solve_time": solve_time,
            "deadline_miss": bool(miss),
        }

    def summary(self, skipped: int = 0) -> dict[str, Any]:
        """Statistics: period (and its jitter, the deviation from nominal), lateness, step and solve times."""
        jitter = [abs(p - self.period) for p in self.periods]
        return {
            "nominal_period": self.period,
            "deadline": self.deadline,
            "steps": len(self.step_times),
            "deadline_misses": self.misses,
            "skipped_slots": skipped,
            "period": _stats(self.periods),
            "jitter": _stats(jitter),
            "lateness": _stats(self.lateness),
            "step_time": _stats(self.step_times),
            "solve_time": _stats(self.solve_times),
        }
