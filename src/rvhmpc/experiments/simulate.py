"""The closed loop of a landing in simulation: ``simulate(pilot, plant, deck) -> LandingResult``.

In the spirit of python-control's ``input_output_response``: the loop knows nothing of the plant's kind
(the differences live behind the :class:`~rvhmpc.plants.Plant` protocol) nor of the controller's insides
(the :class:`~rvhmpc.mission.LandingPilot` owns its step log). At the control rate (``mpc.dt``):

1. the deck pose is measured (:class:`~rvhmpc.platform.sensing.DeckSensor`) and fed to the pilot, from
   ``-scenario.observe_time`` on (the deck estimator converges before the run);
2. from ``-scenario.hover_time`` the pilot steps: it holds the start position until t = 0, where the
   landing is engaged;
3. the command is applied to the plant. With a computation delay (``scenario.delay``: the measured solve
   time, or a fixed value, possibly longer than a period) a command computed at t_k takes effect at
   t_k + delay and the previous one stays in force until then, as on an onboard computer (the paper's
   Table IV effect);
4. touchdown ends the run: a landing-gear foot on the moving deck surface (``touchdown.event =
   "contact"``, checked every ``TOUCHDOWN_CHECK_DT``; a foot on the deck's edge is a miss), or the plan's
   arrival (``"arrival"``: the paper's analytical simulations score the state where the N = 1 plan
   arrives). A run that is never committed within ``scenario.t_max`` never became feasible.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mission import LandingOutcome, LandingPilot, LandingResult, Phase, PilotStep
from rvhmpc.mpc.vhmpc import StepStatus
from rvhmpc.plants.base import Plant
from rvhmpc.plants.touchdown import TouchdownDetector, TouchdownReport
from rvhmpc.platform.sensing import DeckSensor, read_deck
from rvhmpc.platform.state import DeckMotion
from rvhmpc.types import Command, VehicleState

__all__ = ["TOUCHDOWN_CHECK_DT", "command_segments", "simulate"]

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


@dataclass
class _Run:
    """Mutable state of one simulated run."""

    vehicle: VehicleState
    active: Command | None = None
    touchdown: TouchdownReport | None = None


def simulate(
    pilot: LandingPilot,
    plant: Plant,
    deck: DeckMotion,
    sensor: DeckSensor,
    *,
    delay: Callable[[float], float] | None = None,
    on_step: Callable[[PilotStep, VehicleState], None] | None = None,
    on_commit: Callable[[float], None] | None = None,
    state_sensor: Callable[[float, VehicleState], VehicleState | None] | None = None,
) -> LandingResult:
    """Run one landing in closed loop (module docstring). Everything else comes from ``pilot.cfg``.

    Parameters
    ----------
    pilot : LandingPilot
        Reset and in ``HOLD``; its hold point defaults to the plant's state.
    plant : Plant
        Reset to the initial state at t = -scenario.hover_time.
    deck : DeckMotion
        The true deck motion (touchdown detection, the trajectory).
    sensor : DeckSensor
        Measures the deck for the pilot (:func:`~rvhmpc.platform.sensing.read_deck`: a camera sensor also
        gets the vehicle's state and may deliver several frames, or none, per period).
    delay : callable, optional
        Computation delay [s] as a function of the measured solve time [s]; default none.
    on_step : callable, optional
        Called after every control step with the pilot's step and the vehicle state (e.g. progress).
    on_commit : callable, optional
        Called with the time of the (first) commit (e.g. :meth:`rvhmpc.plants.WindField.start_gust`).
    state_sensor : callable, optional
        What the pilot sees of the vehicle state at time t: ``(t, true state) -> state or None`` (a dropout,
        a stale or corrupted measurement: fault injection); default the true state.

    Returns
    -------
    LandingResult
    """
    cfg = pilot.cfg
    dt = cfg.mpc.dt
    n_obs = int(round(cfg.scenario.observe_time / dt))
    n_hold = int(round(cfg.scenario.hover_time / dt))
    k_max = int(math.ceil(cfg.scenario.t_max / dt))
    detector = TouchdownDetector.from_config(cfg)
    contact = detector if cfg.touchdown.event == "contact" else None
    run = _Run(plant.state)
    traj: list[list[float]] = []
    pilot.hold_at(run.vehicle.position, float(run.vehicle.euler[2]))
    pending: list[tuple[float, Command]] = []
    for k in range(-max(n_obs, n_hold), k_max):
        t = k * dt
        if k >= -n_obs:
            for meas in read_deck(sensor, t, run.vehicle):
                pilot.observe(meas)
        if k < -n_hold:
            continue
        if k == 0:
            pilot.engage(t)
        seen = run.vehicle if state_sensor is None else state_sensor(t, run.vehicle)
        step = pilot.step(t, seen, None if seen is not run.vehicle else plant.exact_axis_states())
        if on_step is not None:
            on_step(step, run.vehicle)
        if step.committed and on_commit is not None and pilot.go_arounds == 0:
            on_commit(t)
        if k < 0:  # holding: the command applies at once, for the whole period
            run.vehicle = plant.step(step.command, dt)
            run.active = step.command
            _sample(traj, run.vehicle, deck)
        else:
            d = 0.0 if (delay is None or run.active is None) else delay(step.record.solve_time)
            pending.append((t + d, step.command))
            segments, run.active = command_segments(run.active, pending, t, dt)
            _apply(plant, segments, deck, contact, run, traj)
            if run.touchdown is None and cfg.touchdown.event == "arrival" and _arrives(step):
                run.touchdown = detector.report(run.vehicle, deck.state(run.vehicle.t))
        if run.touchdown is not None:
            break
    return _result(pilot, run, traj)


def _arrives(step: PilotStep) -> bool:
    """The plan executed this period was the N = 1 plan of the nominal window: it arrives now."""
    return (
        step.phase is Phase.LANDING
        and step.mpc is not None
        and step.mpc.N == 1
        and step.mpc.status is StepStatus.OPTIMAL
    )


def _sample(traj: list[list[float]], vehicle: VehicleState, deck: DeckMotion) -> None:
    d = deck.state(vehicle.t)
    traj.append([vehicle.t, *vehicle.position, *d.position, *d.euler])


def _apply(
    plant: Plant,
    segments,
    deck: DeckMotion,
    detector: TouchdownDetector | None,
    run: _Run,
    traj: list[list[float]],
) -> None:
    """Apply the period's command segments; with a detector, check for contact every TOUCHDOWN_CHECK_DT."""
    for cmd, dur in segments:
        n_sub = max(1, int(round(dur / TOUCHDOWN_CHECK_DT)))
        for _ in range(n_sub):
            run.vehicle = plant.step(cmd, dur / n_sub)
            _sample(traj, run.vehicle, deck)
            if detector is not None:
                run.touchdown = detector.check(run.vehicle, deck.state(run.vehicle.t))
                if run.touchdown is not None:
                    return


def _traj_array(traj: list[list[float]]) -> NDArray[np.float64]:
    return np.array(traj) if traj else np.zeros((0, 10))


def _never_feasible_message(pilot: LandingPilot) -> str:
    cfg = pilot.cfg
    last = next((r for r in reversed(pilot.records) if r.phase == "approach"), None)
    where = (
        ""
        if last is None
        else (
            f"; the last approach state was {np.round(last.position - last.deck_position, 2).tolist()} m "
            "from the deck"
        )
    )
    return (
        f"never feasible: no horizon N <= {cfg.mpc.N_max} ({cfg.mpc.N_max * cfg.mpc.dt:.2f} s) reached the "
        "deck "
        f"within the tightened constraints before t_max = {cfg.scenario.t_max} s{where}. Start closer (Sec. "
        "V-B gives the feasible initial region), raise mpc.N_max or t_max, or check mission.approach_height"
    )


def _result(pilot: LandingPilot, run: _Run, traj) -> LandingResult:
    cfg = pilot.cfg
    common = dict(
        records=tuple(pilot.records),
        config=cfg,
        tubes=pilot.tubes,
        trajectory=_traj_array(traj),
        time_to_commit=pilot.time_to_commit,
        go_arounds=pilot.go_arounds,
    )
    td = run.touchdown
    if td is None:
        if pilot.t_commit is None:
            msg = _never_feasible_message(pilot)
            log.error(msg)
            return LandingResult(LandingOutcome.NEVER_FEASIBLE, False, None, (msg,), message=msg, **common)
        msg = f"no touchdown within t_max = {cfg.scenario.t_max} s"
        return LandingResult(LandingOutcome.TIMEOUT, False, None, (msg,), message=msg, **common)
    reasons = tuple(r.value for r in td.reasons(cfg.touchdown))
    if not td.on_deck:
        outcome = LandingOutcome.MISSED_DECK
    elif reasons:
        outcome = LandingOutcome.TOUCHDOWN_OUT_OF_TOLERANCE
    else:
        outcome = LandingOutcome.LANDED
    where = "on the deck" if td.on_deck else "ON THE DECK'S EDGE (a miss)"
    msg = (
        f"touchdown {where} at t = {td.time:.2f} s: position error {td.position_error:.3f} m, normal speed "
        f"{td.normal_speed:.2f} m/s, tangential {td.tangential_speed:.2f} m/s, attitude error "
        f"{math.degrees(td.attitude_error):.1f} deg"
    )
    return LandingResult(outcome, not reasons, td, reasons, message=msg, **common)
