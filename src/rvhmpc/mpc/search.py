"""The horizon search of eq. (7g)/(13) in Python, over any per-horizon solver (the readable path).

Used by :class:`rvhmpc.mpc.vhmpc.RobustVHMPC` for ``solver="reference"`` and for solver factories; the
``"fast"`` solver runs the same search in compiled code (:mod:`rvhmpc.mpc.step_kernel`), and the tests
check that both pick the same horizons. Solver results are validated: a solution with the wrong horizon,
shape, a non-finite plan or cost is replaced by an infeasible "solver-error" entry; a solver that raises
makes the whole search fail with :class:`SolverFailure`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.types import HorizonSolution, HorizonSolver

__all__ = ["GenericStep", "SolverFailure", "candidate_horizons", "search", "search_order"]

log = logging.getLogger(__name__)


class SolverFailure(RuntimeError):
    """A per-horizon solver raised; the step degrades to the safe input."""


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


def search_order(window: Sequence[int], N_prev: int | None) -> list[int]:
    """The window from its centre N_prev - 1 (clipped; a first step: the shortest) outwards:
    c, c + 1, c - 1, c + 2, ... -- the order most likely to find the winner first."""
    lo, hi = window[0], window[-1]
    c = lo if N_prev is None else min(max(N_prev - 1, lo), hi)
    out = []
    for d in range(hi - lo + 1):
        for N in (c,) if d == 0 else (c + d, c - d):
            if lo <= N <= hi:
                out.append(N)
    return out


@dataclass(frozen=True)
class GenericStep:
    """Outcome of :func:`search`: per-axis solutions by N, the pick, and how it was reached."""

    sols: dict[str, dict[int, HorizonSolution]]
    order: tuple[int, ...]
    best: int | None
    fallback: bool
    deadline_hit: bool
    solver_errors: int


def _checked(sol, N: int, n: int, m: int) -> tuple[HorizonSolution, bool]:
    """The solution if well formed, else an infeasible "solver-error" entry (and False)."""
    ok = isinstance(sol, HorizonSolution) and sol.N == N
    if ok and sol.feasible:
        z, v = np.asarray(sol.z, dtype=float), np.asarray(sol.v, dtype=float)
        ok = (
            z.shape == (N + 1, n)
            and v.shape == (N, m)
            and math.isfinite(float(sol.cost))
            and bool(np.isfinite(z).all() and np.isfinite(v).all())
        )
    if ok:
        return sol, True
    log.error("solver returned a malformed solution for N=%d: %r", N, sol)
    return HorizonSolution(N, False, math.inf, None, None, "solver-error"), False


class _Tables:
    """Solutions gathered by the search and the eq. (13) pick over them."""

    def __init__(self, solvers, xm, rm, sm, gamma: float) -> None:
        self.solvers, self.xm, self.rm, self.sm, self.gamma = solvers, xm, rm, sm, gamma
        self.sols: dict[str, dict[int, HorizonSolution]] = {a: {} for a in solvers}
        self.errors = 0

    def solve(self, horizons: Sequence[int]) -> None:
        for a, s in self.solvers.items():
            try:
                if self.sm is None:
                    got = s.solve(self.xm[a], self.rm[a], horizons)
                else:
                    got = s.solve(self.xm[a], self.rm[a], horizons, slope=self.sm[a])
            except Exception as exc:  # any failure of a third-party solver degrades the step
                log.exception("axis %s: the per-horizon solver raised", a)
                raise SolverFailure(f"axis {a}: {type(exc).__name__}: {exc}") from exc
            got = list(got) if got is not None else []
            if len(got) != len(horizons):
                log.error("axis %s: solver returned %d solutions for %d horizons", a, len(got), len(horizons))
                got = [None] * len(horizons)
            qp = s.qp
            for N, sol in zip(horizons, got):
                sol, ok = _checked(sol, N, qp.n, qp.m)
                self.errors += not ok
                self.sols[a][N] = sol

    def joint_cost(self, N: int) -> float:
        """gamma N + sum_i J_i (eq. 13); inf if an axis is infeasible."""
        axis = [self.sols[a][N] for a in self.sols]
        if not all(s.feasible for s in axis):
            return math.inf
        return self.gamma * N + sum(s.cost for s in axis)

    def best(self) -> int | None:
        """The feasible N of least joint cost (ties: the shorter horizon)."""
        Ns = sorted(next(iter(self.sols.values())))
        ok = [N for N in Ns if math.isfinite(self.joint_cost(N))]
        return min(ok, key=lambda N: (self.joint_cost(N), N)) if ok else None


def search(
    solvers: Mapping[str, HorizonSolver],
    xm: Mapping[str, NDArray],
    rm: Mapping[str, NDArray],
    sm: Mapping[str, NDArray] | None,
    window: Sequence[int],
    N_prev: int | None,
    N_max: int,
    gamma: float,
    deadline_ns: int = 0,
) -> GenericStep:
    """Eq. (7g) window, fallback widening and the eq. (13) pick with per-horizon solvers.

    Without a deadline (``deadline_ns = 0``) each axis' solver gets the whole window in one call; with one
    (absolute ``time.perf_counter_ns`` value) the horizons are solved one at a time in
    :func:`search_order` and the search stops once the clock has passed it.
    """
    tab = _Tables(solvers, xm, rm, sm, gamma)
    order: list[int] = []
    hit = False
    if deadline_ns <= 0:
        tab.solve(list(window))
        order += list(window)
    else:
        for N in search_order(window, N_prev):
            tab.solve([N])
            order.append(N)
            if time.perf_counter_ns() >= deadline_ns:
                hit = True
                break
    best = tab.best()
    lo, hi = window[0], window[-1]
    fallback = False
    while best is None and not hit and (lo > 1 or hi < N_max):
        fallback = True
        for N in (lo - 1, hi + 1):
            if 1 <= N <= N_max and not hit:
                tab.solve([N])
                order.append(N)
                hit = deadline_ns > 0 and time.perf_counter_ns() >= deadline_ns
        lo, hi = max(1, lo - 1), min(N_max, hi + 1)
        best = tab.best()
    return GenericStep(tab.sols, tuple(order), best, fallback, hit, tab.errors)
