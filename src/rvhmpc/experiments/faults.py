"""Fault injection: the controller under faults it must survive without a NaN, inf or out-of-bound command.

Each fault is a named change to one landing (:data:`FAULTS`): disturbances beyond W, vehicle-state dropouts
and stale states, NaN/inf in the deck measurement, jumps of the deck measurement, a solver that raises or
returns garbage. :func:`run_fault` lands once with the fault and :func:`check_commands` checks every command
the pilot issued (finite, thrust in [0, T_max], |body rate| within the vehicle's limits). ``benchmarks/
fault_table.py`` runs them all on both plants and writes ``docs/faults.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.scenario import Scenario
from rvhmpc.mission import LandingResult
from rvhmpc.mpc.vhmpc import make_solver
from rvhmpc.platform.sensing import DeckSensor
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = ["FAULTS", "CommandCheck", "Fault", "check_commands", "run_fault"]


@dataclass(frozen=True)
class Fault:
    """One fault: how it changes the vehicle-state stream, the deck measurements, the plant, the solver."""

    name: str
    description: str
    w_scale: float = 1.0
    """Linear plant: the disturbance drawn from w_scale * W (the tube is designed for W)."""
    state: Callable[[int, VehicleState], VehicleState | None] | None = None
    """(step index, true state) -> what the pilot receives."""
    deck: Callable[[int, DeckMeasurement], DeckMeasurement] | None = None
    """(measurement index, measurement) -> what the deck estimator receives."""
    solver: str | None = None
    """"raise" or "garbage": replace the controller's per-horizon solver by a faulty one."""


def _every(n: int, k: int) -> bool:
    return k > 0 and k % n == 0


class _Stale:
    """Repeats the state of every 10th step for the next 3 steps (a frozen telemetry stream)."""

    def __init__(self) -> None:
        self.held: VehicleState | None = None

    def __call__(self, k: int, s: VehicleState) -> VehicleState:
        if k % 10 == 0:
            self.held = s
        return self.held if (self.held is not None and k % 10 in (1, 2, 3)) else s


def _nan_deck(k: int, m: DeckMeasurement) -> DeckMeasurement:
    if _every(5, k):
        bad = np.array([np.nan, np.inf, 0.0]) if k % 2 else np.array([np.inf, 0.0, -np.inf])
        return dataclasses.replace(m, position=m.position + bad)
    return m


def _jump_deck(k: int, m: DeckMeasurement) -> DeckMeasurement:
    return (
        dataclasses.replace(m, position=m.position + np.array([0.5, -0.3, 0.4]))
        if 410 <= k % 500 < 420
        else m
    )


FAULTS: dict[str, Fault] = {
    f.name: f
    for f in (
        Fault("w2x", "disturbance 2x W (linear plant)", w_scale=2.0),
        Fault("w5x", "disturbance 5x W (linear plant)", w_scale=5.0),
        Fault("dropouts", "no vehicle state every 4th step", state=lambda k, s: None if _every(4, k) else s),
        Fault("stale", "the vehicle state frozen for 3 steps every 10", state=_Stale()),
        Fault(
            "nan-state",
            "NaN/inf vehicle state (rejected by the sensor: None) every 7th step",
            state=lambda k, s: None if _every(7, k) else s,
        ),
        Fault("nan-deck", "NaN/inf in the deck measurement every 5th sample", deck=_nan_deck),
        Fault("deck-jump", "the deck measurement jumps by 0.7 m for 0.5 s", deck=_jump_deck),
        Fault("solver-raises", "the per-horizon solver raises", solver="raise"),
        Fault("solver-garbage", "the per-horizon solver returns NaN plans", solver="garbage"),
    )
}


@dataclass(frozen=True)
class CommandCheck:
    """What :func:`check_commands` found."""

    commands: int
    non_finite: int
    thrust_out_of_bounds: int
    rates_out_of_bounds: int
    statuses: Mapping[str, int]

    @property
    def ok(self) -> bool:
        return self.non_finite == 0 and self.thrust_out_of_bounds == 0 and self.rates_out_of_bounds == 0


def check_commands(cfg: Config, result: LandingResult) -> CommandCheck:
    """Every command the pilot issued: finite, thrust in [0, T_max], |rates| within the vehicle's limits."""
    v = cfg.vehicle
    lim = v.max_body_rates * (1 + 1e-12)
    nonf = thr = rates = 0
    statuses: dict[str, int] = {}
    for r in result.records:
        statuses[r.status] = statuses.get(r.status, 0) + 1
        vals = np.r_[r.thrust, r.body_rates, r.u]
        if not np.all(np.isfinite(vals)):
            nonf += 1
            continue
        thr += not (0.0 <= r.thrust <= v.max_thrust * (1 + 1e-12))
        rates += bool(np.any(np.abs(r.body_rates) > lim))
    return CommandCheck(len(result.records), nonf, thr, rates, statuses)


class _FaultySensor:
    def __init__(self, sensor: DeckSensor, fault: Callable[[int, DeckMeasurement], DeckMeasurement]) -> None:
        self.sensor, self.fault, self.k = sensor, fault, 0

    def measure(self, t: float, vehicle: VehicleState | None = None) -> DeckMeasurement:
        m = self.fault(self.k, self.sensor.measure(t, vehicle))
        self.k += 1
        return m


class _FaultySolver:
    """A per-horizon solver that raises, or returns NaN plans marked feasible."""

    def __init__(self, inner, mode: str) -> None:
        self.inner, self.mode, self.qp = inner, mode, inner.qp

    def solve(self, x, r, horizons, *args, **kwargs):
        if self.mode == "raise":
            raise RuntimeError("injected solver failure")
        out = self.inner.solve(x, r, horizons, *args, **kwargs)
        return [
            dataclasses.replace(
                s,
                z=None if s.z is None else np.full_like(s.z, np.nan),
                v=None if s.v is None else np.full_like(s.v, np.nan),
                cost=math.nan,
            )
            for s in out
        ]


def run_fault(cfg: Config, tubes: Mapping[str, AxisTube], fault: Fault, initial_offset=None) -> LandingResult:
    """One landing of ``cfg`` under ``fault`` (the run of :class:`~rvhmpc.experiments.scenario.Scenario`)."""
    run = Scenario.compose(cfg, tubes, initial_offset, w_scale=fault.w_scale)
    pilot = run.pilot(tubes)
    if fault.solver is not None:
        mode = fault.solver
        pilot.use_solver(lambda qp: _FaultySolver(make_solver(qp, "fast"), mode))
    steps = {"k": 0}

    def state(t: float, s: VehicleState) -> VehicleState | None:
        steps["k"] += 1
        return fault.state(steps["k"], s)

    return run.fly(
        pilot,
        sensor=None if fault.deck is None else _FaultySensor(run.sensor, fault.deck),
        state_sensor=None if fault.state is None else state,
    )
