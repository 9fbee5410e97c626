"""A landing in simulation: ``simulate(pilot, plant, deck, sensor) -> LandingResult``.

The loop is the one :class:`~rvhmpc.mission.session.LandingSession` of simulation and flight; this module
gives it a simulated vehicle (:class:`SimulatedVehicle`: a :class:`~rvhmpc.plants.Plant`, the true deck
motion for contact detection, the computation delay, a ``state_sensor`` hook) and a stepped clock. In the
spirit of python-control's ``input_output_response``: the loop knows nothing of the plant's kind nor of
the controller's insides (the :class:`~rvhmpc.mission.LandingPilot` owns its step log). At the control
rate (``mpc.dt``):

1. the deck pose is measured (:class:`~rvhmpc.platform.sensing.DeckSensor`) and fed to the pilot, from
   ``-mission.observe_time`` on (the deck estimator converges before the run);
2. from ``-mission.hover_time`` the pilot steps: it holds the start position until t = 0, where the
   landing is engaged;
3. the command is applied to the plant. With a computation delay (``scenario.delay``: the measured solve
   time, or a fixed value, possibly longer than a period) a command computed at t_k takes effect at
   t_k + delay and the previous one stays in force until then, as on an onboard computer (the paper's
   Table IV effect);
4. touchdown ends the run: a landing-gear foot on the moving deck surface (``touchdown.event =
   "contact"``, checked every ``TOUCHDOWN_CHECK_DT``; a foot on the deck's edge is a miss), or the plan's
   arrival (``"arrival"``: the paper's analytical simulations score the state where the N = 1 plan
   arrives). A run that is never committed within ``mission.t_max`` never became feasible (the
   :class:`~rvhmpc.mission.schedule.Schedule`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mission import LandingPilot, LandingResult, PilotStep
from rvhmpc.mission.schedule import Schedule
from rvhmpc.mission.session import DeckSource, LandingSession
from rvhmpc.mission.touchdown import TouchdownDetector, TouchdownReport
from rvhmpc.plants.base import Plant
from rvhmpc.platform.state import DeckMotion
from rvhmpc.types import Command, VehicleState

__all__ = ["TOUCHDOWN_CHECK_DT", "SimulatedVehicle", "command_segments", "simulate"]

log = logging.getLogger(__name__)

#: Times closer than this are the same instant [s].
TIME_EPS = 1e-9
#: Plant sub-steps between touchdown checks during the landing [s].
TOUCHDOWN_CHECK_DT = 0.01


def command_segments(
    active: Command | None, pending: list[tuple[float, Command]], t: float, dt: float
) -> tuple[list[tuple[Command, float]], Command | None]:
    """How the period [t, t + dt] is applied with computation delays (which may exceed dt).

    ``pending`` holds (t_apply, command) in time order: each command computed at some t_k takes effect
    at t_k + delay, and stays until the next one takes effect. The commands taking effect in the period
    are removed from ``pending``.

    Returns
    -------
    segments : list of (Command, duration [s])
    active : Command
        The command in force at the end of the period.
    """
    segments: list[tuple[Command, float]] = []
    cur, end = t, t + dt
    while pending and pending[0][0] <= end - TIME_EPS:
        t_apply, cmd = pending.pop(0)
        if active is not None and t_apply > cur + TIME_EPS:
            segments.append((active, t_apply - cur))
            cur = t_apply
        active = cmd
    if active is None:  # pragma: no cover - the first command always applies within its period
        raise RuntimeError("no command in force")
    segments.append((active, end - cur))
    return segments, active


class SimulatedVehicle:
    """The session's :class:`~rvhmpc.mission.session.Vehicle` port on a simulated plant (module docstring).

    Parameters
    ----------
    plant : Plant
    deck : DeckMotion
        The true deck motion (contact detection, the trajectory's deck columns).
    detector : TouchdownDetector
        The landing gear on the deck surface.
    contact : bool
        Detect contact every ``TOUCHDOWN_CHECK_DT`` (``touchdown.event = "contact"``).
    delay : callable, optional
        Computation delay [s] as a function of the measured solve time [s].
    state_sensor : callable, optional
        What the pilot sees: ``(t, true state) -> state or None``; default the true state (and then the
        plant's exact axis states).
    """

    def __init__(
        self,
        plant: Plant,
        deck: DeckMotion,
        detector: TouchdownDetector,
        contact: bool,
        delay: Callable[[float], float] | None = None,
        state_sensor: Callable[[float, VehicleState], VehicleState | None] | None = None,
    ) -> None:
        self.plant, self.deck, self.detector, self.contact = plant, deck, detector, contact
        self.delay, self.state_sensor = delay, state_sensor
        self.state: VehicleState = plant.state
        self._active: Command | None = None
        self._pending: list[tuple[float, Command]] = []
        self._traj: list[list[float]] = []

    def sense(self, t: float) -> tuple[VehicleState | None, Mapping[str, NDArray[np.float64]] | None]:
        seen = self.state if self.state_sensor is None else self.state_sensor(t, self.state)
        return seen, (self.plant.exact_axis_states() if seen is self.state else None)

    def hold(self, command: Command, dt: float) -> None:
        self.state = self.plant.step(command, dt)
        self._active = command
        self._sample()

    def land(self, t: float, step: PilotStep, dt: float) -> TouchdownReport | None:
        """Apply the period's command segments; with contact detection, check every TOUCHDOWN_CHECK_DT."""
        d = 0.0 if (self.delay is None or self._active is None) else self.delay(step.record.solve_time)
        self._pending.append((t + d, step.command))
        segments, self._active = command_segments(self._active, self._pending, t, dt)
        for cmd, dur in segments:
            n_sub = max(1, int(round(dur / TOUCHDOWN_CHECK_DT)))
            for _ in range(n_sub):
                self.state = self.plant.step(cmd, dur / n_sub)
                self._sample()
                if self.contact:
                    td = self.detector.check(self.state, self.deck.state(self.state.t))
                    if td is not None:
                        return td
        return None

    def arrival(self) -> TouchdownReport:
        return self.detector.report(self.state, self.deck.state(self.state.t))

    def trajectory(self) -> NDArray[np.float64]:
        return np.array(self._traj) if self._traj else np.zeros((0, 10))

    def _sample(self) -> None:
        v, d = self.state, self.deck.state(self.state.t)
        self._traj.append([v.t, *v.position, *d.position, *d.euler])


def simulate(
    pilot: LandingPilot,
    plant: Plant,
    deck: DeckMotion,
    sensor: DeckSource,
    *,
    delay: Callable[[float], float] | None = None,
    on_step: Callable[[PilotStep, VehicleState], None] | None = None,
    on_commit: Callable[[float], None] | None = None,
    state_sensor: Callable[[float, VehicleState], VehicleState | None] | None = None,
    schedule: Schedule | None = None,
) -> LandingResult:
    """Run one landing in closed loop (module docstring): a :class:`~rvhmpc.mission.session.LandingSession`
    of ``pilot`` on the :class:`SimulatedVehicle` of ``plant``. Everything else comes from ``pilot.cfg``.

    Parameters
    ----------
    pilot : LandingPilot
        Reset and in ``HOLD``; its hold point defaults to the plant's state.
    plant : Plant
        Reset to the initial state at t = -mission.hover_time.
    deck : DeckMotion
        The true deck motion (touchdown detection, the trajectory).
    sensor : DeckSource
        Measures the deck for the pilot (:class:`~rvhmpc.platform.sensing.DeckSensor`:
        ``measure(t, vehicle=None)``; a camera sensor may deliver several frames, or none, per period:
        :func:`~rvhmpc.platform.sensing.read_deck`).
    delay : callable, optional
        Computation delay [s] as a function of the measured solve time [s]; default none.
    on_step : callable, optional
        Called after every control step with the pilot's step and the vehicle state (e.g. progress).
    on_commit : callable, optional
        Called with the time of the (first) commit (e.g. :meth:`rvhmpc.plants.WindField.start_gust`).
    state_sensor : callable, optional
        What the pilot sees of the vehicle state at time t: ``(t, true state) -> state or None`` (a dropout,
        a stale or corrupted measurement: fault injection); default the true state.
    schedule : Schedule, optional
        When the run observes, holds, engages (t = 0) and gives up; default that of ``pilot.cfg.mission``.

    Returns
    -------
    LandingResult
    """
    cfg = pilot.cfg
    vehicle = SimulatedVehicle(
        plant,
        deck,
        TouchdownDetector.from_config(cfg),
        cfg.touchdown.event == "contact",
        delay=delay,
        state_sensor=state_sensor,
    )
    session = LandingSession(pilot, vehicle, sensor, schedule=schedule, on_step=on_step, on_commit=on_commit)
    return session.run()
