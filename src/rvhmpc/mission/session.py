"""One landing session: the loop of a landing written once, talking to the world through small ports.

:class:`LandingSession` owns the :class:`~rvhmpc.mission.schedule.Schedule` (observe, hold, engage, give
up), steps a :class:`Pilot` (the :class:`~rvhmpc.mission.LandingPilot`, or a lighter one with the same
members, e.g. the paper's controller-only runs, :mod:`rvhmpc.experiments.paper.linear_landing`) and asks
the judge (:mod:`rvhmpc.mission.judge`) how the landing ended. What it flies and what it sees are ports:

* a :class:`Vehicle`: what the pilot sees of it at t (:meth:`Vehicle.sense`), a hold command applied for a
  period (:meth:`Vehicle.hold`), a landing command applied for a period with the vehicle's own touchdown
  detection (:meth:`Vehicle.land`: a simulated plant's contact on the true deck, or a PX4 link's), the
  touchdown figures of the state now (:meth:`Vehicle.arrival`, for ``touchdown.event = "arrival"``) and the
  trajectory it flew (:meth:`Vehicle.trajectory`);
* a :class:`DeckSource`: a deck measurement at t, given the vehicle state (a camera on the vehicle needs its
  pose at the exposure; a motion-capture sensor ignores it);
* a :class:`Clock`: the control steps (k, t) of the schedule (:class:`SteppedClock` at ``mpc.dt`` in a
  simulation).

At every step: from ``-observe`` the deck is measured and fed to the pilot; from ``-hold`` the pilot steps
on what it sees of the vehicle, holding until the engage (k = 0), where the landing is engaged; a hold
command is applied for the period, a landing command through :meth:`Vehicle.land`; the first touchdown
(contact, or the plan's arrival with ``touchdown.event = "arrival"``) ends the run; none within the
schedule's ``t_max`` is never feasible or a timeout.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any, Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.errors import RvhmpcError
from rvhmpc.mission.judge import aborted, judge_no_touchdown, judge_touchdown, landing_result
from rvhmpc.mission.pilot import Phase, PilotStep
from rvhmpc.mission.records import LandingResult, StepRecord
from rvhmpc.mission.schedule import Schedule
from rvhmpc.mission.touchdown import TouchdownReport
from rvhmpc.mpc.vhmpc import StepStatus
from rvhmpc.platform.sensing import read_deck
from rvhmpc.types import Command, DeckMeasurement, VehicleState

__all__ = [
    "Clock",
    "DeckSource",
    "LandingAborted",
    "LandingSession",
    "Pilot",
    "SteppedClock",
    "Vehicle",
    "plan_arrives",
]


class LandingAborted(RvhmpcError):
    """Raised by a port when the landing cannot go on (the link is lost, the operator has the vehicle):
    the session ends with an ``ABORTED`` result carrying the message."""


class Pilot(Protocol):
    """What the session steps: the members of :class:`~rvhmpc.mission.LandingPilot` it uses."""

    cfg: Config
    records: Sequence[StepRecord]
    t_commit: float | None
    t_engaged: float | None
    go_arounds: int

    @property
    def tubes(self) -> Mapping[str, Any]:
        """The axes' tubes (for the result)."""
        ...

    @property
    def time_to_commit(self) -> float | None:
        """From the engage to the (first) commit [s]."""
        ...

    def hold_at(self, position: NDArray[np.float64], yaw: float) -> None:
        """The position [m] and heading [rad] held before the engage."""
        ...

    def observe(self, meas: DeckMeasurement) -> object:
        """Feed a deck measurement."""
        ...

    def engage(self, t: float | None = None) -> None:
        """Enable the landing at ``t`` [s]."""
        ...

    def step(
        self, t: float, vehicle: VehicleState | None, axis_states: Mapping[str, NDArray[np.float64]] | None
    ) -> PilotStep:
        """The command for ``vehicle`` at ``t`` [s]."""
        ...


class Vehicle(Protocol):
    """What the session flies (module docstring)."""

    @property
    def state(self) -> VehicleState:
        """The vehicle's (true or best known) state now."""
        ...

    def sense(self, t: float) -> tuple[VehicleState | None, Mapping[str, NDArray[np.float64]] | None]:
        """What the pilot sees at ``t`` [s]: a state (None: a dropout) and exact axis states, if any."""
        ...

    def hold(self, command: Command, dt: float) -> None:
        """Apply a hold command for the period ``dt`` [s] (at once, before the engage)."""
        ...

    def land(self, t: float, step: PilotStep, dt: float) -> TouchdownReport | None:
        """Apply the landing step's command over [t, t + dt]; the touchdown report at a contact, else None."""
        ...

    def arrival(self) -> TouchdownReport:
        """The touchdown figures of the state now (the plan's arrival)."""
        ...

    def trajectory(self) -> NDArray[np.float64]:
        """(k, 10) samples [t, vehicle position (3), deck position (3), deck Euler angles (3)]."""
        ...


class DeckSource(Protocol):
    """Deck measurements (a seeded sensor on the true motion, a camera, MAVLink, UDP)."""

    def measure(
        self, t: float, vehicle: VehicleState | None = None
    ) -> DeckMeasurement | list[DeckMeasurement] | None:
        """The deck pose measured at ``t`` [s]; ``vehicle``: the vehicle's state then (for a sensor it
        carries). A camera delivers the frames whose latency elapsed: none, one or several."""
        ...


class Clock(Protocol):
    """The control steps of a schedule."""

    def ticks(self, schedule: Schedule) -> Iterator[tuple[int, float]]:
        """(k, t [s]) of every control step, k = 0 at the engage."""
        ...


class SteppedClock:
    """A simulated clock: the schedule's steps at the control period ``dt`` [s] (t = engage + k dt)."""

    def __init__(self, dt: float) -> None:
        self.dt = dt

    def ticks(self, schedule: Schedule) -> Iterator[tuple[int, float]]:
        for k in schedule.steps(self.dt):
            yield k, schedule.time(k, self.dt)


def plan_arrives(step: PilotStep) -> bool:
    """The plan executed this period was the N = 1 plan of the nominal window: it arrives now."""
    return (
        step.phase is Phase.LANDING
        and step.mpc is not None
        and step.mpc.N == 1
        and step.mpc.status is StepStatus.OPTIMAL
    )


class LandingSession:
    """One landing of ``pilot`` flying ``vehicle`` (module docstring).

    Parameters
    ----------
    pilot : Pilot
        A :class:`~rvhmpc.mission.LandingPilot` reset and in ``HOLD``; its hold point defaults to the
        vehicle's state.
    vehicle : Vehicle
    deck : DeckSource
    clock : Clock, optional
        Default :class:`SteppedClock` at ``mpc.dt``.
    schedule : Schedule, optional
        Default that of ``pilot.cfg.mission``.
    on_step : callable, optional
        Called after every control step with the pilot's step and the vehicle state (e.g. progress).
    on_commit : callable, optional
        Called with the time of the first commit (e.g. :meth:`rvhmpc.plants.WindField.start_gust`).
    """

    def __init__(
        self,
        pilot: Pilot,
        vehicle: Vehicle,
        deck: DeckSource,
        *,
        clock: Clock | None = None,
        schedule: Schedule | None = None,
        on_step: Callable[[PilotStep, VehicleState], None] | None = None,
        on_commit: Callable[[float], None] | None = None,
    ) -> None:
        cfg = pilot.cfg
        self.pilot, self.vehicle, self.deck = pilot, vehicle, deck
        self.dt = cfg.mpc.dt
        self.clock = SteppedClock(self.dt) if clock is None else clock
        self.schedule = Schedule.from_config(cfg.mission) if schedule is None else schedule
        self.on_step, self.on_commit = on_step, on_commit
        self.arrival_event = cfg.touchdown.event == "arrival"

    def run(self) -> LandingResult:
        """Fly the schedule until a touchdown or its end; the judge's result (``ABORTED`` when a port raised
        :class:`LandingAborted`)."""
        try:
            touchdown = self._fly()
        except LandingAborted as exc:
            return landing_result(aborted(str(exc)), self.pilot, self.vehicle.trajectory())
        return self.result(touchdown)

    def _fly(self) -> TouchdownReport | None:
        pilot, vehicle, sch, dt = self.pilot, self.vehicle, self.schedule, self.dt
        n_obs, n_hold = sch.observe_steps(dt), sch.hold_steps(dt)
        start = vehicle.state
        pilot.hold_at(start.position, float(start.euler[2]))
        touchdown: TouchdownReport | None = None
        for k, t in self.clock.ticks(sch):
            if k >= -n_obs:
                for meas in read_deck(self.deck, t, vehicle.state):  # a camera: 0..n frames
                    pilot.observe(meas)
            if k < -n_hold:
                continue
            if k == 0:
                pilot.engage(t)
            seen, axes = vehicle.sense(t)
            step = pilot.step(t, seen, axes)
            if self.on_step is not None:
                self.on_step(step, vehicle.state)
            if step.committed and self.on_commit is not None and pilot.go_arounds == 0:
                self.on_commit(t)
            if k < 0:  # holding: the command applies at once, for the whole period
                vehicle.hold(step.command, dt)
                continue
            touchdown = vehicle.land(t, step, dt)
            if touchdown is None and self.arrival_event and plan_arrives(step):
                touchdown = vehicle.arrival()
            if touchdown is not None:
                break
        return touchdown

    def result(self, touchdown: TouchdownReport | None) -> LandingResult:
        """The judge's :class:`LandingResult` of the run (``touchdown``: the first, or None)."""
        pilot = self.pilot
        cfg = pilot.cfg
        if touchdown is None:
            judgement = judge_no_touchdown(
                pilot.t_commit is not None, self.schedule.t_max, cfg.mpc, pilot.records
            )
        else:
            judgement = judge_touchdown(touchdown, cfg.touchdown)
        return landing_result(judgement, pilot, self.vehicle.trajectory())
