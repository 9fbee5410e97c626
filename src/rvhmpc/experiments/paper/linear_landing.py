"""The paper's analytical simulation (Sec. V-A): eq. (11) discretised, disturbances in W, a static deck.

:class:`LinearLanding` is the worker-side simulator of the Table II campaign. It is built once per
worker (controllers, plant, reference) and reset between runs; one run is the linear-plant branch of
:func:`rvhmpc.experiments.landing.run_landing` step for step:

1. the vehicle starts at hover at ``offset`` from the deck centre, at t = 0;
2. each step the controller (:class:`~rvhmpc.control.architecture.UAVController`) gets the plant's exact
   axis states of eq. (11) and the deck's reference r(k + j) (a static deck: the same reference every
   step), the plant steps one period with a disturbance drawn uniformly in W (``rng.uniform(-1, 1) *
   w_max`` per axis, mapped by G, in the order x, y, z; the generator is the run's);
3. the landing is the arrival of the plan: the first step executed with N* = 1 and the nominal window
   feasible. It is scored with the touchdown figures at the state reached (a point model has no gear);
4. a first step with no feasible horizon is an infeasible start; no arrival within ``t_max`` a timeout.

Resetting is exact: :meth:`UAVController.reset` clears the horizon, the plan and the estimates, and
the fast solver's warm starts only select among exact solutions (a test compares a reused simulator
with a fresh one and with ``run_landing``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.control.architecture import UAVController
from rvhmpc.experiments.landing import LandingOutcome, check_reachable
from rvhmpc.mpc.vhmpc import StepStatus
from rvhmpc.platform import landing_reference, sample_states, static_deck
from rvhmpc.plants import LinearPlant, TouchdownDetector, TouchdownTolerances, VehicleParams, VehicleState
from rvhmpc.tube.design import AxisTube

__all__ = ["LinearLanding", "LinearLandingResult"]


@dataclass(frozen=True)
class LinearLandingResult:
    """One analytical landing.

    Attributes
    ----------
    outcome : LandingOutcome
    success : bool
        Arrival within every ``[touchdown]`` tolerance.
    landing_time : float  [s]
        Time of the arrival (nan without one).
    position_error : float  [m]
        In-plane distance of the centre of mass from the deck centre at arrival (nan without one).
    total_cost : float
        Sum over steps of gamma N* + sum_i J_i at the chosen horizon (the paper's total cost).
    horizons : tuple of int
        N* per step.
    evaluated : tuple of int
        Number of horizons solved per step (window plus any widening).
    solve_times : tuple of float  [s]
        Wall time of each controller step.
    fallback_steps : int
        Steps whose nominal window was infeasible.
    """

    outcome: LandingOutcome
    success: bool
    landing_time: float
    position_error: float
    total_cost: float
    horizons: tuple[int, ...]
    evaluated: tuple[int, ...]
    solve_times: tuple[float, ...]
    fallback_steps: int


class _WDraw:
    """Disturbance in W for :class:`LinearPlant`, drawn from the current run's generator."""

    def __init__(self, tubes: Mapping[str, AxisTube]) -> None:
        self.W = [tubes[a].W for a in ("x", "y", "z")]
        self.rng = np.random.default_rng(0)

    def __call__(self, _t: float) -> tuple[NDArray[np.float64], ...]:
        return tuple(W.G @ (self.rng.uniform(-1.0, 1.0, size=W.dim) * W.w_max) for W in self.W)


class LinearLanding:
    """Reusable analytical landing on a static deck (module docstring).

    Parameters
    ----------
    cfg : Config
        Table I parameters, the vehicle (gear height, mass) and the touchdown tolerances.
    tubes : mapping of str -> AxisTube
    roll_deg, pitch_deg : float  [deg]
        Deck attitude (Sec. V-A: 15 and 30).
    t_max : float  [s]
        Time limit of one run.
    """

    def __init__(self, cfg: Config, tubes: Mapping[str, AxisTube], roll_deg: float, pitch_deg: float,
                 t_max: float) -> None:
        self.cfg, self.tubes, self.t_max = cfg, dict(tubes), float(t_max)
        self.deck = static_deck(np.radians([roll_deg, pitch_deg, 0.0]))
        check_reachable(cfg, self.tubes, self.deck)
        dt, N_max = cfg.mpc.dt, cfg.mpc.N_max
        self.deck_now = self.deck.state(0.0)
        self.ref = landing_reference(sample_states(self.deck, 0.0, dt, N_max), cfg.mpc.v_z_land,
                                     cfg.vehicle.gear_height)
        self._w = _WDraw(self.tubes)
        self.plant = LinearPlant(dt, mass=cfg.vehicle.mass, disturbance=self._w)
        self.detector = TouchdownDetector.from_params(VehicleParams())  # a point model: only the report
        td = cfg.touchdown
        self.tol = TouchdownTolerances(td.position, td.normal_speed, td.tangential_speed,
                                       math.radians(td.attitude_deg))
        self._controllers: dict[int | None, UAVController] = {}

    def controller(self, dN: int | None) -> UAVController:
        """The controller of horizon search width ``dN`` (built once, reset before each run)."""
        if dN not in self._controllers:
            mpc = dataclasses.replace(self.cfg.mpc, dN=dN)
            ctl = UAVController(dataclasses.replace(self.cfg, mpc=mpc), self.tubes)
            # One step before the first run loads the compiled kernels, so no run's solve time includes it.
            hover = VehicleState.hover(np.asarray(self.deck_now.position) + np.array([0.0, 0.0, 1.0]))
            ctl.step(hover, self.ref, self.deck_now, x={"x": np.zeros(3), "y": np.zeros(3), "z": np.array([1.0, 0.0])})
            self._controllers[dN] = ctl
        ctl = self._controllers[dN]
        ctl.reset()
        return ctl

    def run(self, dN: int | None, offset: NDArray[np.float64], rng: np.random.Generator) -> LinearLandingResult:
        """One landing from hover at ``offset`` [m] from the deck centre, disturbances from ``rng``."""
        ctl = self.controller(dN)
        self._w.rng = rng
        start = VehicleState.hover(np.asarray(self.deck_now.position) + np.asarray(offset, float),
                                   yaw=float(self.deck_now.euler[2]), t=0.0)
        self.plant.reset(start)
        vehicle = start
        total, horizons, evaluated, times, fallback = 0.0, [], [], [], 0
        outcome, td = LandingOutcome.TIMEOUT, None
        for k in range(int(math.ceil(self.t_max / self.cfg.mpc.dt))):
            x = dict(zip(("x", "y", "z"), self.plant.axis_states()))
            out = ctl.step(vehicle, self.ref, self.deck_now, x=x)
            res = out.mpc
            if k == 0 and res.status is StepStatus.SAFE_INPUT:
                outcome = LandingOutcome.INFEASIBLE_START
                break
            if math.isfinite(res.J):
                total += res.J
            horizons.append(res.N)
            evaluated.append(len(res.evaluated))
            times.append(res.solve_time)
            fallback += res.status is not StepStatus.OPTIMAL
            vehicle = self.plant.step(out.command, self.cfg.mpc.dt)
            if res.N == 1 and res.status is StepStatus.OPTIMAL:
                td = self.detector.report(vehicle, self.deck.state(vehicle.t))
                break
        if td is not None:
            ok = not td.reasons(self.tol)
            outcome = LandingOutcome.LANDED if ok else LandingOutcome.TOUCHDOWN_OUT_OF_TOLERANCE
        nan = math.nan
        return LinearLandingResult(
            outcome=outcome,
            success=outcome is LandingOutcome.LANDED,
            landing_time=td.time if td else nan,
            position_error=td.position_error if td else nan,
            total_cost=total,
            horizons=tuple(horizons),
            evaluated=tuple(evaluated),
            solve_times=tuple(times),
            fallback_steps=int(fallback),
        )
