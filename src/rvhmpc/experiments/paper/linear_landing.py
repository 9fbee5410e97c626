"""The paper's analytical simulation (Sec. V-A): eq. (11) discretised, disturbances in W, a static deck.

:class:`LinearLanding` is the worker-side simulator of the Table II campaign. It is built once per
worker (one horizon search per dN, the reference) and reset between runs; one run reproduces the
linear-plant branch of :func:`rvhmpc.experiments.landing.run_landing` step for step, without its
per-step vehicle-state and command conversions:

1. the vehicle starts at hover at ``offset`` from the deck centre, at t = 0;
2. each step the horizon search (:class:`~rvhmpc.mpc.vhmpc.RobustVHMPC`, eq. 13) gets the exact axis
   states of eq. (11) and the deck's reference r(k + j) with the tilt mapped as the UAV controller maps
   it (a static deck: the same reference every step); the axes step x+ = A x + B u + w with the tubes'
   ZOH models and a disturbance drawn uniformly in W (``rng.uniform(-1, 1) * w_max`` per axis, mapped
   by G, in the order x, y, z; the generator is the run's);
3. the landing is the arrival of the plan: the first step executed with N* = 1 and the nominal window
   feasible. It is scored with the touchdown figures at the state reached (a point model has no gear);
4. a first step with no feasible horizon is an infeasible start; no arrival within ``t_max`` a timeout.

Resetting is exact: :meth:`RobustVHMPC.reset` clears the previous horizon and plan and
:meth:`FastSolver.reset_warm_start` the active sets and certificates, whose reuse changes the rounding
of a solution (1e-12 in the total cost) though not the solution, so a run's numbers do not depend on
the runs its worker did before (a test compares a reused simulator with a fresh one bit for bit and with
``run_landing``: same horizons, arrival time, position error and total cost). The yaw is
left out: with the deck's yaw at 0 it changes none of the touchdown figures.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.control.architecture import flat_tilt_reference
from rvhmpc.experiments.landing import LandingOutcome, check_reachable
from rvhmpc.models import AXES
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus
from rvhmpc.plants import TouchdownDetector, TouchdownTolerances, VehicleParams, VehicleState
from rvhmpc.plants.linear import flat_tilt_attitude
from rvhmpc.platform import landing_reference, sample_states, static_deck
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


class LinearLanding:
    """Reusable analytical landing on a static deck (module docstring).

    Parameters
    ----------
    cfg : Config
        Table I parameters, the vehicle (gear height) and the touchdown tolerances.
    tubes : mapping of str -> AxisTube
        The tubes; their (A, B) are the exact ZOH models of eq. (11) that the plant steps.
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
        ref = landing_reference(sample_states(self.deck, 0.0, dt, N_max), cfg.mpc.v_z_land, cfg.vehicle.gear_height)
        rx, ry = flat_tilt_reference(ref)  # the controller's reference, constant for a static deck
        self.ref = {"x": rx, "y": ry, "z": ref.z}
        self.detector = TouchdownDetector.from_params(VehicleParams())  # a point model: only the report
        td = cfg.touchdown
        self.tol = TouchdownTolerances(td.position, td.normal_speed, td.tangential_speed,
                                       math.radians(td.attitude_deg))
        self._controllers: dict[int | None, RobustVHMPC] = {}

    def controller(self, dN: int | None) -> RobustVHMPC:
        """The horizon search of width ``dN`` (built once, reset before each run)."""
        if dN not in self._controllers:
            ctl = RobustVHMPC.from_tubes(self.tubes, dataclasses.replace(self.cfg.mpc, dN=dN))
            # One step before the first run loads the compiled kernels, so no run's solve time includes it.
            ctl.step({"x": np.zeros(3), "y": np.zeros(3), "z": np.array([1.0, 0.0])}, self.ref)
            self._controllers[dN] = ctl
        ctl = self._controllers[dN]
        ctl.reset()
        for solver in ctl.solvers.values():  # warm starts change rounding (1e-12), not solutions: clear them
            reset_warm = getattr(solver, "reset_warm_start", None)
            if reset_warm is not None:
                reset_warm()
        return ctl

    def _disturbance(self, rng: np.random.Generator) -> list[NDArray[np.float64]]:
        """w_i = G_i (d * w_max_i), d uniform in [-1, 1]^n, axes in the order x, y, z."""
        return [t.W.G @ (rng.uniform(-1.0, 1.0, size=t.W.dim) * t.W.w_max) for t in self._axes]

    @property
    def _axes(self) -> list[AxisTube]:
        return [self.tubes[a] for a in AXES]

    def _vehicle(self, t: float, x: dict[str, NDArray[np.float64]]) -> VehicleState:
        """The vehicle state the axis states stand for (as :class:`LinearPlant` reports it)."""
        roll, pitch, _ = flat_tilt_attitude(float(x["x"][2]), float(x["y"][2]), 0.0)
        pos = (x["x"][0], x["y"][0], x["z"][0])
        vel = (x["x"][1], x["y"][1], x["z"][1])
        return VehicleState.from_euler(t, pos, vel, (roll, pitch, 0.0), np.zeros(3))

    def run(self, dN: int | None, offset: NDArray[np.float64], rng: np.random.Generator) -> LinearLandingResult:
        """One landing from hover at ``offset`` [m] from the deck centre, disturbances from ``rng``."""
        ctl = self.controller(dN)
        p0 = np.asarray(self.deck_now.position) + np.asarray(offset, float)
        x = {"x": np.array([p0[0], 0.0, 0.0]), "y": np.array([p0[1], 0.0, 0.0]), "z": np.array([p0[2], 0.0])}
        dt = self.cfg.mpc.dt
        total, horizons, evaluated, times, fallback = 0.0, [], [], [], 0
        outcome, td = LandingOutcome.TIMEOUT, None
        for k in range(math.ceil(self.t_max / dt)):
            res = ctl.step(x, self.ref)
            if k == 0 and res.status is StepStatus.SAFE_INPUT:
                outcome = LandingOutcome.INFEASIBLE_START
                break
            if math.isfinite(res.J):
                total += res.J
            horizons.append(res.N)
            evaluated.append(len(res.evaluated))
            times.append(res.solve_time)
            fallback += res.status is not StepStatus.OPTIMAL
            w = self._disturbance(rng)
            x = {a: t.A @ x[a] + t.B[:, 0] * res.u[a][0] + wa for (a, t), wa in zip(self.tubes.items(), w)}
            if res.N == 1 and res.status is StepStatus.OPTIMAL:
                t_arr = (k + 1) * dt
                td = self.detector.report(self._vehicle(t_arr, x), self.deck.state(t_arr))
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
