"""Robust variable-horizon MPC: the horizon search of eq. (7g) over one or several decoupled axes.

At step k the candidate horizons are

    N in [N*_{k-1} - 1 - dN, N*_{k-1} - 1 + dN]  intersected with  [1, N_max]          (eq. 7g)

and the controller picks the N minimising gamma N + sum_i J_i(x_i(k), N) (eq. 6 for one axis, eq. 13
for the UAV's three axes); an axis infeasible at N makes N infeasible. Proposition 1: if the disturbance
stays in W, N*_{k-1} - 1 is always feasible (recursive feasibility). The applied input of axis i is
u_i = v_i(0) + K_i (x_i - z_i(0)) (eq. 3).

Rules the paper leaves open, and ours:
- **First step** (no N*_{k-1}): every horizon in [1, N_max] is searched.
- **All-horizons mode**: ``dN=None`` (``"all"`` in the config and on the command line) searches
  [1, N_max] at every step.
- **Fallback** (the paper's practical extension): when every candidate is infeasible, the window is
  widened by one on each side, step by step, until a feasible horizon is found or it covers
  [1, N_max]. The result then reports ``fallback_used`` and ``guarantee=False``.
- **Nothing feasible** even over [1, N_max]: the **safe input** is the tube feedback around the last
  feasible plan, shifted by the steps elapsed, u = v(j) + K (x - z(j)), clipped to U; once that plan is
  exhausted, u = K (x - z_last), clipped. Status ``SAFE_INPUT``; never NaN.
- **Target reached**: when N*_{k-1} = 1 the nominal plan reached r at this step; the result says
  ``target_reached`` (the caller stops, e.g. at touchdown). The search still runs on [1, max(1, dN)]
  so a caller may continue.
"""

from __future__ import annotations

import enum
import logging
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.types import AxisQP, HorizonSolution, HorizonSolver

if TYPE_CHECKING:  # pragma: no cover
    from rvhmpc.config import MPCConfig
    from rvhmpc.tube.design import AxisTube

__all__ = ["RobustVHMPC", "StepResult", "StepStatus", "candidate_horizons", "make_solver"]

log = logging.getLogger(__name__)

#: Inputs outside U by more than this (after clipping) are reported in the status.
INPUT_TOL = 1e-6


class StepStatus(enum.Enum):
    """Outcome of one controller step."""

    OPTIMAL = "optimal"
    """A candidate of the nominal window was feasible (the guarantee of Proposition 1 holds)."""
    FALLBACK_WIDENED = "fallback-widened"
    """Every candidate was infeasible; a widened window gave a feasible horizon (no guarantee)."""
    SAFE_INPUT = "safe-input"
    """No horizon was feasible; the safe input of the module docstring was applied."""


def candidate_horizons(N_prev: int | None, dN: int | None, N_max: int) -> tuple[int, ...]:
    """Eq. (7g): [N_prev - 1 - dN, N_prev - 1 + dN] intersected with [1, N_max].

    ``N_prev=None`` (first step) or ``dN=None`` (all-horizons mode) give [1, N_max]. When N_prev = 1 the
    window is [1, max(1, dN)].
    """
    if N_prev is None or dN is None:
        return tuple(range(1, N_max + 1))
    c = N_prev - 1
    lo, hi = max(1, c - dN), min(N_max, max(c + dN, 1))
    return tuple(range(lo, hi + 1))


def make_solver(qp: AxisQP, kind: str | Callable[[AxisQP], HorizonSolver] = "fast") -> HorizonSolver:
    """A per-horizon solver for ``qp``: "reference" (Clarabel), "fast" (exact condensed layer) or a factory."""
    if callable(kind):
        return kind(qp)
    if kind == "reference":
        return ReferenceSolver(qp)
    if kind == "fast":
        from rvhmpc.mpc.fast import FastSolver

        return FastSolver(qp)
    raise ValueError(f"solver: must be 'fast', 'reference' or a factory, got {kind!r}")


@dataclass(frozen=True)
class StepResult:
    """Everything one step of the controller decided.

    Attributes
    ----------
    N : int
        Chosen horizon N*_k (0 when no horizon was feasible).
    u : dict of str -> (m_i,) ndarray
        Applied input per axis, within U.
    z, v : dict of str -> ndarray or None
        Nominal plan per axis for the chosen N ((N+1, n_i) and (N, m_i)).
    candidates : tuple of int
        The nominal window of eq. (7g).
    evaluated : tuple of int
        Every horizon solved (the window, plus any widening).
    cost : dict of int -> float
        gamma N + sum_i J_i per evaluated N; inf when infeasible.
    axis_cost : dict of str -> dict of int -> float
        J_i per axis and N.
    feasible : dict of int -> bool
    status : StepStatus
    fallback_used : bool
    guarantee : bool
        True when the recursive-feasibility argument covers this step (nominal window feasible).
    target_reached : bool
        The previous plan had N = 1: its nominal state reached the target at this step.
    solver_status : dict of str -> dict of int -> str
    solve_time : float  [s]
        Wall time of the whole step (all axes, all horizons).
    """

    N: int
    u: dict[str, NDArray[np.float64]]
    z: dict[str, NDArray[np.float64] | None]
    v: dict[str, NDArray[np.float64] | None]
    candidates: tuple[int, ...]
    evaluated: tuple[int, ...]
    cost: dict[int, float]
    axis_cost: dict[str, dict[int, float]]
    feasible: dict[int, bool]
    status: StepStatus
    fallback_used: bool
    guarantee: bool
    target_reached: bool
    solver_status: dict[str, dict[int, str]] = field(default_factory=dict)
    solve_time: float = 0.0

    @property
    def J(self) -> float:
        """gamma N* + sum_i J_i at the chosen horizon (inf if none)."""
        return self.cost.get(self.N, float("inf"))


class RobustVHMPC:
    """Robust VH-MPC over one or several axes sharing one horizon (eq. 7 and eq. 13).

    Parameters
    ----------
    qps : AxisQP or mapping of str -> AxisQP
        Problem data per axis (all with the same N_max).
    gamma : float
        Weight of N in the objective (Table I: 0.5).
    dN : int or None
        Window half-width; 0 = shrinking horizon; None = all horizons.
    solver : "fast", "reference" or callable
        Per-horizon solver kind or factory (AxisQP -> HorizonSolver); "fast" (the default, as in the
        config) is the exact condensed layer, "reference" Clarabel on the sparse problem.
    u_max : mapping of str -> (m,) array, optional
        Original input bounds U per axis, for clipping the applied input; default: +-inf.
    """

    def __init__(
        self,
        qps: AxisQP | Mapping[str, AxisQP],
        gamma: float = 0.5,
        dN: int | None = 1,
        solver: str | Callable[[AxisQP], HorizonSolver] = "fast",
        u_max: Mapping[str, NDArray[np.float64]] | None = None,
    ) -> None:
        if isinstance(qps, AxisQP):
            qps = {qps.name: qps}
        if not qps:
            raise ValueError("qps: need at least one axis")
        if not (np.isfinite(gamma) and gamma >= 0):
            raise ValueError(f"gamma: must be >= 0, got {gamma}")
        if dN is not None and dN < 0:
            raise ValueError(f"dN: must be >= 0 (or None for all horizons), got {dN}")
        n_max = {qp.N_max for qp in qps.values()}
        if len(n_max) != 1:
            raise ValueError(f"qps: every axis needs the same N_max, got {sorted(n_max)}")
        self.qps = dict(qps)
        self.N_max = n_max.pop()
        self.gamma = float(gamma)
        self.dN = dN
        self.solvers = {name: make_solver(qp, solver) for name, qp in self.qps.items()}
        self.u_max = {
            name: np.full(qp.m, np.inf) if u_max is None else np.asarray(u_max[name], float)
            for name, qp in self.qps.items()
        }
        self.reset()

    @classmethod
    def from_tubes(cls, tubes: Mapping[str, AxisTube], mpc: MPCConfig) -> RobustVHMPC:
        """The controller of ``mpc`` (Table I: gamma, dN, N_max, solver) over certified tubes.

        Parameters
        ----------
        tubes : mapping of str -> AxisTube
            One certified tube per axis (e.g. :func:`rvhmpc.tube.design_tubes`); the inputs are clipped
            to each tube's original bound U.
        mpc : MPCConfig

        Examples
        --------
        >>> from rvhmpc import load_config, design_tubes, RobustVHMPC
        >>> cfg = load_config()
        >>> ctl = RobustVHMPC.from_tubes(design_tubes(cfg), cfg.mpc)  # doctest: +SKIP
        """
        from rvhmpc.mpc.types import AxisQP

        qps = {a: AxisQP.from_tube(t, mpc.N_max) for a, t in tubes.items()}
        return cls(qps, gamma=mpc.gamma, dN=mpc.dN, solver=mpc.solver, u_max={a: t.u_max for a, t in tubes.items()})

    @property
    def single(self) -> bool:
        return len(self.qps) == 1

    def reset(self) -> None:
        """Forget the previous horizon and plan (the next step is a first step)."""
        self.N_prev: int | None = None
        self._last_plan: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None
        self._since_plan = 0

    def _as_map(self, value, what: str) -> dict[str, NDArray[np.float64]]:
        if isinstance(value, Mapping):
            missing = set(self.qps) - set(value)
            if missing:
                raise ValueError(f"{what}: missing axes {sorted(missing)}")
            return {k: np.asarray(value[k], float) for k in self.qps}
        if self.single:
            return {next(iter(self.qps)): np.asarray(value, float)}
        raise ValueError(f"{what}: give a mapping axis -> array for a multi-axis controller")

    def _solve(self, x, r, horizons, slope=None) -> dict[str, list[HorizonSolution]]:
        if slope is None:
            return {name: self.solvers[name].solve(x[name], r[name], horizons) for name in self.qps}
        # Time-to-go offset r^N_j = r_j + (N - j) s_j: one reference per horizon (interim path; the
        # compiled step solves them together).
        out: dict[str, list[HorizonSolution]] = {name: [] for name in self.qps}
        for N in horizons:
            w = np.maximum(N - np.arange(self.N_max + 1), 0)[:, None]
            for name in self.qps:
                rN = r[name][: self.N_max + 1] + w * slope[name][: self.N_max + 1]
                out[name] += self.solvers[name].solve(x[name], rN, [N])
        return out

    def step(self, x, r, slope=None) -> StepResult:
        """One control step.

        Parameters
        ----------
        x : (n,) ndarray or mapping of str -> (n_i,) ndarray
            Measured state(s) x(k).
        r : (>= N_max + 1, n) ndarray or mapping of str -> ndarray
            Reference(s); row j is r(k + j).

        Returns
        -------
        StepResult
        """
        t0 = time.perf_counter()
        xm, rm = self._as_map(x, "x"), self._as_map(r, "r")
        target_reached = self.N_prev == 1
        window = candidate_horizons(self.N_prev, self.dN, self.N_max)
        sm = None if slope is None else self._as_map(slope, "slope")
        sols = self._solve(xm, rm, window, sm)
        evaluated = list(window)
        fallback = False
        tables = self._tables(sols)
        best = self._pick(tables)
        lo, hi = window[0], window[-1]
        while best is None and (lo > 1 or hi < self.N_max):
            fallback = True
            new = [N for N in (lo - 1, hi + 1) if 1 <= N <= self.N_max]
            lo, hi = max(1, lo - 1), min(self.N_max, hi + 1)
            more = self._solve(xm, rm, new, sm)
            for name in sols:
                sols[name].extend(more[name])
            evaluated.extend(new)
            tables = self._tables(sols)
            best = self._pick(tables)
        costs, axis_cost, feas, sstat = tables
        if best is not None:
            N = best
            chosen = {a: next(s for s in sols[a] if s.N == N) for a in self.qps}
            z = {a: chosen[a].z for a in self.qps}
            v = {a: chosen[a].v for a in self.qps}
            u = {}
            for a, qp in self.qps.items():
                ua = v[a][0] + qp.K @ (xm[a] - z[a][0])
                u[a] = self._clip(a, ua)
            self.N_prev = N
            self._last_plan = {a: (z[a], v[a]) for a in self.qps}
            self._since_plan = 0
            status = StepStatus.FALLBACK_WIDENED if fallback else StepStatus.OPTIMAL
        else:
            N = 0
            z = {a: None for a in self.qps}
            v = {a: None for a in self.qps}
            u = self._safe_input(xm)
            status = StepStatus.SAFE_INPUT
            self.N_prev = None  # restart the search from the full range next step
            log.warning("no feasible horizon in [1, %d]: safe input applied", self.N_max)
        return StepResult(
            N=N,
            u=u,
            z=z,
            v=v,
            candidates=tuple(window),
            evaluated=tuple(sorted(evaluated)),
            cost=costs,
            axis_cost=axis_cost,
            feasible=feas,
            status=status,
            fallback_used=fallback or status is StepStatus.SAFE_INPUT,
            guarantee=status is StepStatus.OPTIMAL,
            target_reached=target_reached,
            solver_status=sstat,
            solve_time=time.perf_counter() - t0,
        )

    def _pick(self, tables: tuple) -> int | None:
        """The feasible N of least gamma N + sum_i J_i (ties: the shorter horizon)."""
        costs, _, feas, _ = tables
        ok = [N for N, f in feas.items() if f]
        if not ok:
            return None
        return min(ok, key=lambda N: (costs[N], N))

    def _tables(self, sols: dict[str, list[HorizonSolution]]) -> tuple:
        """Per-N tables: total cost, per-axis cost, joint feasibility, per-axis solver status."""
        by_n = {a: {s.N: s for s in lst} for a, lst in sols.items()}
        Ns = sorted(next(iter(by_n.values())))
        axis_cost = {a: {N: d[N].cost for N in Ns} for a, d in by_n.items()}
        sstat = {a: {N: d[N].status for N in Ns} for a, d in by_n.items()}
        feas = {N: all(d[N].feasible for d in by_n.values()) for N in Ns}
        costs = {
            N: (self.gamma * N + sum(axis_cost[a][N] for a in by_n)) if feas[N] else float("inf") for N in Ns
        }
        return costs, axis_cost, feas, sstat

    def _clip(self, axis: str, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The input clipped to U; a non-finite input (never expected from the solvers) becomes 0."""
        um = self.u_max[axis]
        if not np.isfinite(u).all():  # a last line of defence: never emit NaN
            log.error("axis %s: non-finite input %s replaced by 0", axis, u)
            u = np.zeros_like(u)
        clipped = np.minimum(np.maximum(u, -um), um)
        if log.isEnabledFor(logging.DEBUG) and np.max(np.abs(clipped - u)) > INPUT_TOL:
            log.debug("axis %s: input clipped to U by %.2e", axis, float(np.max(np.abs(clipped - u))))
        return clipped

    def _safe_input(self, x: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
        out = {}
        self._since_plan += 1
        for a, qp in self.qps.items():
            if self._last_plan is None:
                out[a] = self._clip(a, np.zeros(qp.m))
                continue
            z, v = self._last_plan[a]
            j = self._since_plan
            if j < len(v):
                ua = v[j] + qp.K @ (x[a] - z[j])
            else:
                ua = qp.K @ (x[a] - z[-1])
            out[a] = self._clip(a, ua)
        return out
