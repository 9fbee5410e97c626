"""Many landings on the linear plant under one deck (the paper's analytical simulation, Sec. V-A; the Table
II campaign), with the pilot, the plant and the deck reused between runs.

:class:`LinearLanding` is built once per worker from a configuration with ``scenario.plant = "linear"``
and a fixed deck phase (every run sees the same deck motion). It keeps one pilot per horizon search width
(:class:`~rvhmpc.experiments.paper.pilots.PilotPool`, reset before each run), the deck (memoised and
checked once, :func:`~rvhmpc.experiments.scenario.check_reachable`) and the linear plant (reset to the
start, its generator re-seeded; it keeps its exact ZOH maps). A run's random draws follow from
``scenario.seed`` as in :func:`~rvhmpc.experiments.landing.run_landing`.

Two paths give the same landing:

- :meth:`LinearLanding.run`: :func:`~rvhmpc.experiments.simulate.simulate` (the deck predictor, the
  reference, the phases, every step recorded), i.e. ``run_landing`` of the run's configuration;
- :meth:`LinearLanding.run_fast`: the same :class:`~rvhmpc.mission.session.LandingSession`, with the
  pilot's :class:`~rvhmpc.control.UAVController` alone (:class:`ControllerPilot`) stepped on the plant's
  exact axis states, for the case where the pilot's other work is constant or void: a static
  deck predicted exactly (the landing reference and the descent slope are the same every step, so they
  are computed once, by the functions the pilot uses), no delay and no delay compensation, no hold
  before the landing, the plan's arrival as the landing event. The disturbance estimate does not enter
  the linear plant (it steps the axis inputs). A step without a plan (no feasible horizon), where the
  pilot would approach or go around, hands the run to :meth:`run`. A run costs about a third of a
  ``simulate`` run (``benchmarks/bench_experiments.py`` on two idle cores: 12.0 against 37.4 s for 1000
  runs of one dN; the whole table 89 s, against 361 s through ``simulate``, beyond Table II's 5 min);
  the difference is the pilot's per-step deck prediction and reference, the plant's touchdown sub-steps
  and the records.

Tests check that :meth:`run` equals ``run_landing``, that :meth:`run_fast` equals :meth:`run` (horizons,
arrival, touchdown figures, total cost) and that a reused pilot gives the same landing as a fresh one.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.paper.pilots import MemoDeck, PilotPool
from rvhmpc.experiments.scenario import (
    check_reachable,
    deck_sensor,
    delay_model,
    make_plant,
    run_streams,
    start_state,
)
from rvhmpc.experiments.simulate import simulate
from rvhmpc.mission import LandingOutcome, LandingPilot, LandingResult, Phase, PilotStep
from rvhmpc.mission.records import StepRecord
from rvhmpc.mission.schedule import Schedule
from rvhmpc.mission.session import LandingSession
from rvhmpc.mission.touchdown import TouchdownDetector, TouchdownReport
from rvhmpc.mpc.vhmpc import StepStatus
from rvhmpc.plants.base import Plant
from rvhmpc.platform import make_deck
from rvhmpc.platform.reference import descent_slope, landing_reference
from rvhmpc.platform.state import DeckMotion
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import Command, DeckMeasurement, VehicleState

__all__ = ["ArrivalRun", "ControllerPilot", "LinearLanding"]

#: Step statuses with a plan (any other leaves the committed landing: the fast path hands over).
_PLANNED = (StepStatus.OPTIMAL, StepStatus.FALLBACK_WIDENED)


@dataclass(frozen=True, eq=False)
class ArrivalRun:
    """What a Table II row needs of one landing (from either path of :class:`LinearLanding`).

    Attributes
    ----------
    outcome : LandingOutcome
    touchdown : TouchdownReport or None
        At the plan's arrival (None: no arrival).
    reasons : tuple of str
        The ``[touchdown]`` criteria the arrival fails.
    horizons : tuple of int
        N* of every landing step.
    evaluated : tuple of int
        Horizons solved at every landing step (the window and any widening).
    costs : tuple of float
        gamma N* + sum_i J_i of every landing step (inf without a plan).
    statuses : tuple of str
        The MPC status of every landing step.
    solve_times : tuple of float  [s]
        Wall time of every landing step's horizon search.
    simulated : bool
        The run went through :func:`simulate` (:meth:`LinearLanding.run`).
    """

    outcome: LandingOutcome
    touchdown: TouchdownReport | None
    reasons: tuple[str, ...]
    horizons: tuple[int, ...]
    evaluated: tuple[int, ...]
    costs: tuple[float, ...]
    statuses: tuple[str, ...]
    solve_times: tuple[float, ...]
    simulated: bool

    @property
    def success(self) -> bool:
        return self.outcome is LandingOutcome.LANDED

    @property
    def total_cost(self) -> float:
        """Sum of the finite step costs (:attr:`LandingResult.cumulative_cost`)."""
        return float(sum(c for c in self.costs if math.isfinite(c)))

    @classmethod
    def from_result(cls, res: LandingResult, simulated: bool = True) -> ArrivalRun:
        """The row of ``res`` (``simulated``: it came from :func:`simulate`, not the fast path)."""
        steps = res.steps
        return cls(
            res.outcome,
            res.touchdown,
            tuple(res.reasons) if res.touchdown is not None else (),
            tuple(int(s.N) for s in steps),
            tuple(len(s.cost) for s in steps),
            tuple(s.J for s in steps),
            tuple(s.status for s in steps),
            tuple(float(s.solve_time) for s in steps),
            simulated,
        )


class LinearLanding:
    """Reusable landings on the linear plant under the deck of ``cfg`` (module docstring).

    Parameters
    ----------
    cfg : Config
        ``scenario.plant = "linear"``, ``deck.phase`` fixed; the runs may differ in ``mpc.dN`` and
        ``scenario.seed`` (:meth:`run`).
    tubes : mapping of str -> AxisTube

    Raises
    ------
    ConfigError
        When the plant is not the linear one, the deck phase is random, or the deck is unreachable.
    """

    def __init__(self, cfg: Config, tubes: Mapping[str, AxisTube]) -> None:
        if cfg.scenario.plant != "linear":
            raise ConfigError(
                f"scenario.plant: LinearLanding simulates the linear plant, got {cfg.scenario.plant!r}"
            )
        if cfg.deck.phase is None:
            raise ConfigError(
                "deck.phase: LinearLanding shares one deck motion between runs; give a fixed phase"
            )
        self.cfg = cfg
        self.deck = MemoDeck(make_deck(cfg))
        check_reachable(cfg, tubes, self.deck)
        self.pilots = PilotPool(tubes)
        self._rng = np.random.default_rng(0)  # re-seeded before every run
        self.plant = make_plant(
            cfg, VehicleState.hover(np.array([0.0, 0.0, 5.0])), self._rng, tubes=tubes
        )  # reset per run; the disturbances drawn from the flown tubes' W
        self.detector = TouchdownDetector.from_config(cfg)
        self.controller_only = _constant_pilot_work(cfg)
        """The controller-only path of :meth:`run_fast` applies (module docstring); else it is :meth:`run`."""

    def config(self, seed: int, dN: int | None) -> Config:
        """The configuration of one run: ``cfg`` with ``scenario.seed`` and ``mpc.dN``."""
        c = self.cfg
        return dataclasses.replace(
            c, mpc=dataclasses.replace(c.mpc, dN=dN), scenario=dataclasses.replace(c.scenario, seed=int(seed))
        )

    def run(self, seed: int, offset: NDArray[np.float64], dN: int | None) -> LandingResult:
        """One landing from hover at ``offset`` [m] from the deck centre.

        Parameters
        ----------
        seed : int
            ``scenario.seed`` of the run (the plant's disturbances, the deck sensor).
        offset : (3,) ndarray  [m]
        dN : int or None
            ``mpc.dN`` of the run (None: every horizon).

        Returns
        -------
        LandingResult
            Its ``config`` is the run's.
        """
        cfg, pilot = self._prepare(seed, offset, dN)
        res = simulate(pilot, self.plant, self.deck, deck_sensor(cfg, self.deck), delay=delay_model(cfg))
        return self.pilots.result_for(cfg, res)

    def _prepare(self, seed: int, offset: NDArray[np.float64], dN: int | None) -> tuple[Config, LandingPilot]:
        """The run's configuration and reset pilot; the plant reset to the start, its stream re-seeded."""
        cfg = self.config(seed, dN)
        self._rng.bit_generator.state = run_streams(cfg).plant.bit_generator.state  # as Scenario.compose
        self.plant.reset(start_state(cfg, self.deck, np.asarray(offset, float)))
        return cfg, self.pilots.get(cfg, self.deck)

    def run_fast(self, seed: int, offset: NDArray[np.float64], dN: int | None) -> ArrivalRun:
        """The landing of :meth:`run` (same arguments), by the fast path when it applies (module "
        "docstring)."""
        if self.controller_only:
            cfg, pilot = self._prepare(seed, offset, dN)
            out = self._controller_only(cfg, pilot)
            if out is not None:
                return out
        return ArrivalRun.from_result(self.run(seed, offset, dN))

    def _controller_only(self, cfg: Config, pilot: LandingPilot) -> ArrivalRun | None:
        """The pilot's controller on the plant until the plan arrives, a :class:`LandingSession` of a
        :class:`ControllerPilot`; None at a step without a plan."""
        fast = ControllerPilot(pilot)
        vehicle = _StepVehicle(self.plant, self.deck, self.detector)
        schedule = Schedule(observe=0.0, hold=0.0, t_max=cfg.mission.t_max)
        try:
            res = LandingSession(fast, vehicle, _NO_DECK, schedule=schedule).run()
        except _NoPlan:
            return None  # no plan: the pilot approaches or goes around from here, so simulate it
        return ArrivalRun.from_result(res, simulated=False)


class _NoPlan(Exception):
    """A step of :class:`ControllerPilot` without a plan (the run leaves the fast path)."""


class ControllerPilot:
    """The session's :class:`~rvhmpc.mission.session.Pilot` of the fast path: ``pilot``'s controller on the
    constant landing reference of a static deck predicted exactly (module docstring).

    The reference r(k + j) and the descent slope are those the pilot computes (the same functions), once;
    the landing is engaged and committed at the engage; a step without a plan raises (the run is then
    simulated). Every step is recorded as the pilot records it.
    """

    def __init__(self, pilot: LandingPilot) -> None:
        cfg = pilot.cfg
        self.cfg, self._pilot, self.controller = cfg, pilot, pilot.controller
        deck = pilot.predict_deck(0.0, cfg.mpc.N_max)
        self._deck = deck[0]
        self._ref = landing_reference(deck, cfg.mpc.v_z_land, cfg.vehicle.gear_height)
        self._slope = descent_slope(self._ref, cfg.mpc.dt) if cfg.mission.descent == "normal" else None
        self.records: list[StepRecord] = []
        self.t_engaged: float | None = None
        self.t_commit: float | None = None
        self.go_arounds = 0

    @property
    def tubes(self) -> dict[str, AxisTube]:
        return self._pilot.tubes

    @property
    def time_to_commit(self) -> float | None:
        return 0.0 if self.t_commit is not None else None

    def hold_at(self, position: NDArray[np.float64], yaw: float) -> None:
        """No hold on the fast path (``mission.hover_time = 0``)."""

    def observe(self, meas: DeckMeasurement) -> None:
        """The deck is static and known: nothing to estimate."""

    def engage(self, t: float | None = None) -> None:
        """The controller's first step is over [1, N_max]; the landing is committed from here."""
        self._pilot.engage(t)
        self.t_engaged = self.t_commit = t

    def step(
        self, t: float, vehicle: VehicleState | None, axis_states: Mapping[str, NDArray[np.float64]] | None
    ) -> PilotStep:
        if vehicle is None:  # pragma: no cover - the plant's own state is always there
            raise _NoPlan
        out = self.controller.step(vehicle, self._ref, axis_states, self._slope)
        res = out.mpc
        if res.status not in _PLANNED:
            raise _NoPlan
        rec = self._pilot.record(
            t, Phase.LANDING, vehicle, out.x, out.ref, res.z, out.command, res, self._deck
        )
        self.records.append(rec)
        return PilotStep(out.command, Phase.LANDING, rec, res, out)


class _StepVehicle:
    """The session's vehicle port of the fast path: the plant stepped once per control period (no contact
    sub-steps: the plan's arrival is the landing event), no trajectory kept."""

    def __init__(self, plant: Plant, deck: DeckMotion, detector: TouchdownDetector) -> None:
        self.plant, self.deck, self.detector = plant, deck, detector

    @property
    def state(self) -> VehicleState:
        return self.plant.state

    def sense(self, t: float) -> tuple[VehicleState, Mapping[str, NDArray[np.float64]]]:
        return self.plant.state, self.plant.exact_axis_states()

    def hold(self, command: Command, dt: float) -> None:
        self.plant.step(command, dt)

    def land(self, t: float, step: PilotStep, dt: float) -> TouchdownReport | None:
        self.plant.step(step.command, dt)
        return None

    def arrival(self) -> TouchdownReport:
        v = self.plant.state
        return self.detector.report(v, self.deck.state(v.t))

    def trajectory(self) -> NDArray[np.float64]:
        return np.zeros((0, 10))


class _NoDeck:
    """The fast path's deck source: nothing to measure (the deck is static and known)."""

    def measure(self, t: float, vehicle: VehicleState | None = None) -> None:
        return None


_NO_DECK = _NoDeck()


def _constant_pilot_work(cfg: Config) -> bool:
    """The pilot's work besides its controller is constant or void (module docstring: the fast path)."""
    return (
        cfg.deck.kind == "static"
        and not cfg.deck.use_ekf
        and cfg.scenario.delay == "none"
        and cfg.control.delay_compensation == 0.0
        and cfg.mission.hover_time == 0.0
        and cfg.touchdown.event == "arrival"
    )
