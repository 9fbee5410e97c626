"""Robust variable-horizon MPC: the horizon search of eq. (7g) over one or several decoupled axes.

At step k the candidate horizons are

    N in [N*_{k-1} - 1 - dN, N*_{k-1} - 1 + dN]  intersected with  [1, N_max]          (eq. 7g)

and the controller picks the N minimising gamma N + sum_i J_i(x_i(k), N) (eq. 6 for one axis, eq. 13
for the UAV's three axes; J_i includes the tube-offset term ||x_i - z_i(0)||^2_{Qe} of
:mod:`rvhmpc.mpc.types` when the axis has one); an axis infeasible at N makes N infeasible.
Proposition 1: if the disturbance stays in W, N*_{k-1} - 1 is always feasible (recursive feasibility;
the tube-offset term changes only the cost, so it holds for every weight). The applied input of axis i
is u_i = v_i(0) + K_i (x_i - z_i(0)) (eq. 3), clipped to U.

With ``solver="fast"`` the whole step runs in one compiled call (:mod:`rvhmpc.mpc.engine`); any other
solver goes through the Python search of :mod:`rvhmpc.mpc.search`. Both follow these rules (the paper
leaves them open):

- **First step** (no N*_{k-1}): every horizon in [1, N_max] is searched.
- **All-horizons mode**: ``dN=None`` (``"all"`` in the config and on the command line) searches
  [1, N_max] at every step.
- **Fallback**: when every candidate is infeasible, the window is widened by one on each side, step by
  step, until a feasible horizon is found or it covers [1, N_max] (``FALLBACK_WIDENED``).
- **Deadline** (``deadline_ms``): candidates are solved from N*_{k-1} - 1 outwards; once the step's wall
  time exceeds the deadline the best feasible horizon found so far is applied and ``deadline_hit`` is
  set. None: the whole window is searched (the exact eq. 7g/13 result).
- **Safe input** (nothing feasible, or a deadline hit before anything feasible was found): the tube
  feedback around the last applied plan, shifted by the steps elapsed, u = v(j) + K (x - z(j)), clipped
  to U; once that plan is exhausted u = K (x - z_last); with no plan at all u = 0. Status ``SAFE_INPUT``.
- **Invalid input** (NaN or inf in x, r or the slope): nothing is solved; per axis the safe input above,
  without the feedback term on an axis whose state is not finite. Status ``INVALID_INPUT``.
- **Solver error** (a per-horizon solver raised): the safe input; status ``SOLVER_ERROR``.
- After a safe, invalid or failed step the next step is a first step (the tube argument is broken).
- **Target reached**: when N*_{k-1} = 1 the nominal plan reached r at this step; the result says
  ``target_reached`` (the caller stops, e.g. at touchdown). The search still runs on [1, max(1, dN)].
- **guarantee** is True only where Proposition 1 covers the step (see :class:`StepResult`).

Wrong shapes are programming errors and raise ValueError naming the argument; values never raise.
"""

# shape: long because the horizon search of eq. (7g) and its result types are one concept

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.result import LazyMapping, StepResult, StepStatus
from rvhmpc.mpc.search import SolverFailure, candidate_horizons, search
from rvhmpc.mpc.status import status_text
from rvhmpc.mpc.types import AxisQP, HorizonSolver

_R_FOUND, _R_INVALID = 0, 2  # rvhmpc.mpc.step_kernel.R_FOUND / R_INVALID (not imported: it needs numba)
_OPTIMAL, _FALLBACK = StepStatus.OPTIMAL, StepStatus.FALLBACK_WIDENED

if TYPE_CHECKING:  # pragma: no cover
    from rvhmpc.config import MPCConfig
    from rvhmpc.tube.design import AxisTube

__all__ = ["RobustVHMPC", "StepResult", "StepStatus", "candidate_horizons", "make_solver"]

log = logging.getLogger(__name__)


def make_solver(qp: AxisQP, kind: str | Callable[[AxisQP], HorizonSolver] = "fast") -> HorizonSolver:
    """A per-horizon solver for ``qp``: "reference" (Clarabel), "fast" (exact condensed layer) or a
    factory."""
    if callable(kind):
        return kind(qp)
    if kind == "reference":
        return ReferenceSolver(qp)
    if kind == "fast":
        from rvhmpc.mpc.fast import FastSolver

        return FastSolver(qp)
    raise ValueError(f"solver: must be 'fast', 'reference' or a factory, got {kind!r}")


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
        "fast" (the default, as in the config): the whole step in one compiled call; "reference": Clarabel
        on the sparse problem; a factory AxisQP -> HorizonSolver (e.g. ``lambda qp: ReferenceSolver(qp,
        tube=False)`` for the non-robust baseline).
    u_max : mapping of str -> (m,) array, optional
        Original input bounds U per axis, for clipping the applied input; default: +-inf.
    deadline_ms : float, optional
        Wall-time budget of a step [ms] (module docstring); None = exact search.
    """

    def __init__(
        self,
        qps: AxisQP | Mapping[str, AxisQP],
        gamma: float = 0.5,
        dN: int | None = 1,
        solver: str | Callable[[AxisQP], HorizonSolver] = "fast",
        u_max: Mapping[str, NDArray[np.float64]] | None = None,
        deadline_ms: float | None = None,
    ) -> None:
        if isinstance(qps, AxisQP):
            qps = {qps.name: qps}
        if not qps:
            raise ValueError("qps: need at least one axis")
        if not (np.isfinite(gamma) and gamma >= 0):
            raise ValueError(f"gamma: must be >= 0, got {gamma}")
        if dN is not None and dN < 0:
            raise ValueError(f"dN: must be >= 0 (or None for all horizons), got {dN}")
        if deadline_ms is not None and not (math.isfinite(deadline_ms) and deadline_ms > 0):
            raise ValueError(
                f"deadline_ms: must be a positive number of milliseconds or None, got {deadline_ms}"
            )
        n_max = {qp.N_max for qp in qps.values()}
        if len(n_max) != 1:
            raise ValueError(f"qps: every axis needs the same N_max, got {sorted(n_max)}")
        if not (callable(solver) or solver in ("fast", "reference")):
            raise ValueError(f"solver: must be 'fast', 'reference' or a factory, got {solver!r}")
        self.qps = dict(qps)
        self.N_max = n_max.pop()
        self.gamma = float(gamma)
        self.dN = dN
        self.deadline_ms = deadline_ms
        self.u_max = {
            name: np.full(qp.m, np.inf) if u_max is None else np.asarray(u_max[name], float).reshape(qp.m)
            for name, qp in self.qps.items()
        }
        self.engine = None
        self.solvers: dict[str, HorizonSolver] = {}
        if solver == "fast":
            from rvhmpc.mpc.engine import CompiledSearch
            from rvhmpc.mpc.numba_jit import CLOCK_SUPPORTED

            if deadline_ms is not None and not CLOCK_SUPPORTED:
                raise ValueError(
                    "deadline_ms: the compiled search reads CLOCK_MONOTONIC, which this "
                    "platform lacks; use deadline_ms = None or solver = 'reference'"
                )
            self.engine = CompiledSearch(self.qps, self.u_max, self.gamma)
        else:
            self.solvers = {name: make_solver(qp, solver) for name, qp in self.qps.items()}
        self._dims = [(a, qp.n, qp.m) for a, qp in self.qps.items()]
        self._names = list(self.qps)
        self._into_turn = None
        self.reset_plan()

    @classmethod
    def from_tubes(cls, tubes: Mapping[str, AxisTube], mpc: MPCConfig) -> RobustVHMPC:
        """The controller of ``mpc`` (Table I: gamma, dN, N_max, solver; deadline_ms, the tube-offset
        weight Qe_i = ``mpc.tube_offset_weight`` Q_i and the terminal-phase weight on the tilt states,
        ``mpc.terminal_tilt_weight`` over ``mpc.terminal_tilt_steps``, of :mod:`rvhmpc.mpc.types`) over
        certified tubes.

        Examples
        --------
        >>> from rvhmpc import load_config, design_tubes, RobustVHMPC
        >>> cfg = load_config()
        >>> ctl = RobustVHMPC.from_tubes(design_tubes(cfg), cfg.mpc)  # doctest: +SKIP
        """
        qps = {
            a: AxisQP.from_tube(
                t,
                mpc.N_max,
                mpc.tube_offset_weight,
                _tilt_weight(t, mpc),
                mpc.terminal_tilt_steps,
            )
            for a, t in tubes.items()
        }
        return cls(
            qps,
            gamma=mpc.gamma,
            dN=mpc.dN,
            solver=mpc.solver,
            u_max={a: t.u_max for a, t in tubes.items()},
            deadline_ms=mpc.deadline_ms,
        )

    @property
    def single(self) -> bool:
        return len(self.qps) == 1

    def reset(self) -> None:
        """Back to a freshly constructed controller: :meth:`reset_plan` and every solver's warm starts
        (active sets, factorisations, certificates, DAQP working sets) cleared, so the next steps are bit
        for bit those of a new controller. Path counters and timers keep counting."""
        self.reset_plan()
        if self.engine is not None:
            self.engine.reset_warm_start()
        for solver in self.solvers.values():
            reset_warm = getattr(solver, "reset_warm_start", None)
            if reset_warm is not None:
                reset_warm()

    def reset_plan(self) -> None:
        """Forget the previous horizon and plan only (the next step is a first step over [1, N_max]); the
        warm starts are kept (they change speed and rounding, ~1e-12, never a verdict)."""
        self.N_prev: int | None = None
        self._last_plan: (
            tuple[Mapping[str, NDArray[np.float64]], Mapping[str, NDArray[np.float64]]] | None
        ) = None
        self._since_plan = 0

    def nbytes(self) -> int:
        """Bytes of the fast layer's offline data and warm-start state (0 for other solvers)."""
        return 0 if self.engine is None else self.engine.nbytes()

    # ------------------------------------------------------------------ inputs
    def _as_map(self, value, what: str) -> dict[str, NDArray[np.float64]]:
        if type(value) is dict or isinstance(value, Mapping):
            missing = set(self.qps) - set(value)
            if missing:
                raise ValueError(f"{what}: missing axes {sorted(missing)}")
            return {k: np.asarray(value[k], float) for k in self.qps}
        if self.single:
            return {next(iter(self.qps)): np.asarray(value, float)}
        raise ValueError(f"{what}: give a mapping axis -> array for a multi-axis controller")

    def _check_shapes(self, xm, rm, sm) -> None:
        Nm = self.N_max
        for a, n, _ in self._dims:
            if xm[a].shape != (n,):
                raise ValueError(f"x: expected shape ({n},) for axis {a!r}, got {xm[a].shape}")
            for what, arr in (("r", rm[a]), ("slope", None if sm is None else sm[a])):
                if arr is not None and (arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] < Nm + 1):
                    raise ValueError(
                        f"{what}: expected a reference of shape (N_max + 1, n) = ({Nm + 1}, {n}) for axis "
                        f"{a!r} (row j is time k + j), got {arr.shape}"
                    )

    # ------------------------------------------------------------------ the step
    def step(self, x, r, slope=None) -> StepResult:
        """One control step.

        Parameters
        ----------
        x : (n,) ndarray or mapping of str -> (n_i,) ndarray
            Measured state(s) x(k).
        r : (>= N_max + 1, n) ndarray or mapping of str -> ndarray
            Reference(s); row j is r(k + j).
        slope : like ``r``, optional
            Approach slope s per axis: horizon N is solved against r^N_j = r_j + (N - j) s_j (so
            r^N_N = r_N; see :mod:`rvhmpc.mpc.types`). The constraints and the terminal equality do not
            depend on s, so Proposition 1 and every infeasibility proof are untouched. None = zeros, the
            paper's problem exactly (bit for bit the results without the argument).

        Returns
        -------
        StepResult
        """
        t0 = time.perf_counter_ns()
        xm, rm = self._as_map(x, "x"), self._as_map(r, "r")
        sm = None if slope is None else self._as_map(slope, "slope")
        self._check_shapes(xm, rm, sm)
        n_prev = self.N_prev
        window = candidate_horizons(n_prev, self.dN, self.N_max)
        deadline = 0 if self.deadline_ms is None else t0 + int(self.deadline_ms * 1e6)
        if self.engine is not None:
            return self._step_compiled(xm, rm, sm, n_prev, window, deadline, t0)
        if not all(self._finite(xm[a], rm[a], None if sm is None else sm[a]) for a in self.qps):
            return self._degraded(StepStatus.INVALID_INPUT, xm, window, n_prev, t0)
        try:
            res = search(self.solvers, xm, rm, sm, window, n_prev, self.N_max, self.gamma, deadline)
        except SolverFailure:
            return self._degraded(StepStatus.SOLVER_ERROR, xm, window, n_prev, t0)
        if res.best is None:
            return self._no_plan(
                xm, window, n_prev, res.order, res.fallback, res.deadline_hit, t0, *self._generic_tables(res)
            )
        N = res.best
        z = {a: res.sols[a][N].z for a in self.qps}
        v = {a: res.sols[a][N].v for a in self.qps}
        u = {a: self._clip(a, v[a][0] + qp.K @ (xm[a] - z[a][0])) for a, qp in self.qps.items()}
        return self._applied(
            N,
            u,
            z,
            v,
            window,
            n_prev,
            res.order,
            res.fallback,
            res.deadline_hit,
            res.solver_errors > 0,
            t0,
            *self._generic_tables(res),
        )

    @staticmethod
    def _finite(x, r, s) -> bool:
        Nm1 = r.shape[0]
        return math.isfinite(float(x.sum()) + float(r[:Nm1].sum()) + (0.0 if s is None else float(s.sum())))

    def _generic_tables(self, res):
        sols, gamma = res.sols, self.gamma
        Ns = sorted(res.order)
        feas = LazyMapping(lambda: {N: all(sols[a][N].feasible for a in sols) for N in Ns})
        cost = LazyMapping(
            lambda: {
                N: (gamma * N + sum(sols[a][N].cost for a in sols))
                if all(sols[a][N].feasible for a in sols)
                else math.inf
                for N in Ns
            }
        )
        axis_cost = {a: LazyMapping(lambda a=a: {N: sols[a][N].cost for N in Ns}) for a in sols}
        sstat = {a: LazyMapping(lambda a=a: {N: sols[a][N].status for N in Ns}) for a in sols}
        return cost, axis_cost, feas, sstat, lambda a, N: sols[a][N]

    def _compiled_tables(self, rec, order):
        eng, names = self.engine, list(self.qps)
        Ns = sorted(order)

        def cost():
            jc = rec.jcost
            return {N: float(jc[N - 1]) for N in Ns}

        def feas():
            jc = rec.jcost
            return {N: bool(jc[N - 1] < math.inf) for N in Ns}

        def axis_cost():
            return {a: {N: eng.entry(rec, i, N)[1] for N in Ns} for i, a in enumerate(names)}

        def sstat():
            return {a: {N: status_text(eng.entry(rec, i, N)[0]) for N in Ns} for i, a in enumerate(names)}

        return (
            LazyMapping(cost),
            LazyMapping(axis_cost),
            LazyMapping(feas),
            LazyMapping(sstat),
            lambda a, N: eng.solution(rec, names.index(a), N),
        )

    def _step_compiled(self, xm, rm, sm, n_prev, window, deadline, t0) -> StepResult:
        names = list(self.qps)
        try:
            rec = self.engine.run(
                [xm[a] for a in names],
                [rm[a] for a in names],
                None if sm is None else [sm[a] for a in names],
                n_prev,
                self.dN,
                deadline,
            )
        except Exception:  # a failure of the compiled layer must not stop a running controller
            log.exception("compiled horizon search failed")
            return self._degraded(StepStatus.SOLVER_ERROR, xm, window, n_prev, t0)
        return self._compiled_result(rec, xm, n_prev, window, t0)

    def _compiled_result(self, rec, xm, n_prev, window, t0) -> StepResult:
        if rec.code == _R_INVALID:
            return self._degraded(StepStatus.INVALID_INPUT, xm, window, n_prev, t0)
        order = tuple(rec.order.tolist())
        tables = self._compiled_tables(rec, order)
        if rec.code != _R_FOUND:
            return self._no_plan(xm, window, n_prev, order, rec.fallback, rec.deadline_hit, t0, *tables)
        N, dims = rec.N, self._dims
        Uo = rec.U
        u = {a: Uo[i, :m] for i, (a, n, m) in enumerate(dims)}
        z = LazyMapping(lambda: {a: rec.Z[i, : N + 1, :n] for i, (a, n, m) in enumerate(dims)})
        v = LazyMapping(lambda: {a: rec.V[i, :N, :m] for i, (a, n, m) in enumerate(dims)})
        return self._applied(
            N, u, z, v, window, n_prev, order, rec.fallback, rec.deadline_hit, rec.n_errors > 0, t0, *tables
        )

    def step_into(self, x, r, u_out, slope=None) -> int:
        """One control step that writes the applied input into ``u_out`` and returns N* -- :meth:`step`
        without building its :class:`StepResult`, for a loop that reads only the input.

        The input, N*, the controller's state (N*_{k-1}, the plan kept for the safe input, the warm starts)
        and every rule of the module docstring are those of :meth:`step`, bit for bit; with
        ``solver="fast"`` the step runs in the controller's own preallocated buffers. Any other solver,
        and a step that applies no plan, go through :meth:`step`.

        Parameters
        ----------
        x, r, slope : as for :meth:`step`.
        u_out : mapping of str -> (m_i,) ndarray, or (m,) ndarray for a one-axis controller
            Written in place with the applied input u(k) of each axis.

        Returns
        -------
        int
            N* (0: no plan; the safe input was written and the step's status was not optimal).
        """
        um = u_out if isinstance(u_out, Mapping) else {next(iter(self.qps)): u_out}
        if self.engine is None:
            return self._into_from(self.step(x, r, slope), um)
        t0 = time.perf_counter_ns()
        xm, rm = self._as_map(x, "x"), self._as_map(r, "r")
        sm = None if slope is None else self._as_map(slope, "slope")
        self._check_shapes(xm, rm, sm)
        n_prev, names = self.N_prev, self._names
        deadline = 0 if self.deadline_ms is None else t0 + int(self.deadline_ms * 1e6)
        eng = self.engine
        try:
            turn = eng.run_into(
                [xm[a] for a in names],
                [rm[a] for a in names],
                None if sm is None else [sm[a] for a in names],
                n_prev,
                self.dN,
                deadline,
            )
        except Exception:  # as in step: a failure of the compiled layer must not stop the controller
            log.exception("compiled horizon search failed")
            turn = None
        self._into_turn = turn
        code, N = (_R_INVALID, 0) if turn is None else eng.outcome(turn)
        if code != _R_FOUND:
            window = candidate_horizons(n_prev, self.dN, self.N_max)
            if turn is None:
                res = self._degraded(StepStatus.SOLVER_ERROR, xm, window, n_prev, t0)
            else:
                res = self._compiled_result(eng.record(turn), xm, n_prev, window, t0)
            if self._last_plan is not None:  # it may view a buffer the next step_into reuses
                self._last_plan = tuple({a: np.array(p[a]) for a in names} for p in self._last_plan)
            return self._into_from(res, um)
        Uo, dims = eng.inputs(turn), self._dims
        for i, (a, _, m) in enumerate(dims):
            um[a][:] = Uo[i, :m]
        self.N_prev = N
        self._last_plan = (
            LazyMapping(lambda: {a: eng.record(turn).Z[i, : N + 1, :n] for i, (a, n, m) in enumerate(dims)}),
            LazyMapping(lambda: {a: eng.record(turn).V[i, :N, :m] for i, (a, n, m) in enumerate(dims)}),
        )
        self._since_plan = 0
        return N

    @property
    def last_record(self):
        """The compiled record (:class:`rvhmpc.mpc.engine.CompiledStep`) of the last :meth:`step_into`
        with the fast solver (valid until the next step_into; None if there is none), for tools that read
        what the step evaluated."""
        turn = getattr(self, "_into_turn", None)
        return None if turn is None or self.engine is None else self.engine.record(turn)

    def _into_from(self, res: StepResult, um) -> int:
        for a in self.qps:
            um[a][:] = res.u[a]
        return res.N

    def _applied(
        self,
        N,
        u,
        z,
        v,
        window,
        n_prev,
        order,
        fallback,
        hit,
        errors,
        t0,
        cost,
        axis_cost,
        feas,
        sstat,
        solution,
    ) -> StepResult:
        self.N_prev = N
        self._last_plan = (z, v)
        self._since_plan = 0
        status = _FALLBACK if fallback else _OPTIMAL
        guarantee = status is _OPTIMAL and n_prev is not None and n_prev >= 2 and not hit and not errors
        return StepResult._make(
            N=N,
            u=u,
            z=z,
            v=v,
            candidates=window,
            evaluated=tuple(sorted(order)),
            cost=cost,
            axis_cost=axis_cost,
            feasible=feas,
            status=status,
            fallback_used=fallback,
            guarantee=guarantee,
            target_reached=n_prev == 1,
            solver_status=sstat,
            solve_time=(time.perf_counter_ns() - t0) * 1e-9,
            deadline_hit=hit,
            order=order,
            _solution=solution,
        )

    def _no_plan(
        self, xm, window, n_prev, order, fallback, hit, t0, cost, axis_cost, feas, sstat, solution
    ) -> StepResult:
        log.warning(
            "no feasible horizon in [1, %d]%s: safe input applied",
            self.N_max,
            " before the deadline" if hit else "",
        )
        u = self._safe_input(xm)
        self.N_prev = None  # restart the search from the full range next step
        return StepResult(
            N=0,
            u=u,
            z={a: None for a in self.qps},
            v={a: None for a in self.qps},
            candidates=window,
            evaluated=tuple(sorted(order)),
            cost=cost,
            axis_cost=axis_cost,
            feasible=feas,
            status=StepStatus.SAFE_INPUT,
            fallback_used=True,
            guarantee=False,
            target_reached=n_prev == 1,
            solver_status=sstat,
            solve_time=(time.perf_counter_ns() - t0) * 1e-9,
            deadline_hit=hit,
            order=order,
            _solution=solution,
        )

    def _degraded(self, status: StepStatus, xm, window, n_prev, t0) -> StepResult:
        log.error("%s: safe input applied", status.value)
        u = self._safe_input(xm)
        self.N_prev = None
        return StepResult(
            N=0,
            u=u,
            z={a: None for a in self.qps},
            v={a: None for a in self.qps},
            candidates=window,
            evaluated=(),
            cost={},
            axis_cost={a: {} for a in self.qps},
            feasible={},
            status=status,
            fallback_used=True,
            guarantee=False,
            target_reached=n_prev == 1,
            solver_status={a: {} for a in self.qps},
            solve_time=(time.perf_counter_ns() - t0) * 1e-9,
        )

    def _clip(self, axis: str, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The input clipped to U; a non-finite input (never expected from the solvers) becomes 0."""
        um = self.u_max[axis]
        if not np.isfinite(u).all():  # a last line of defence: never emit NaN
            log.error("axis %s: non-finite input %s replaced by 0", axis, u)
            u = np.zeros_like(u)
        return np.minimum(np.maximum(u, -um), um)

    def _safe_input(self, x: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
        """Tube feedback around the last plan shifted by the elapsed steps (no feedback where x is not
        finite); K (x - z_last) once the plan is exhausted; 0 without a plan."""
        out = {}
        self._since_plan += 1
        for a, qp in self.qps.items():
            if self._last_plan is None:
                out[a] = self._clip(a, np.zeros(qp.m))
                continue
            z, v = self._last_plan[0][a], self._last_plan[1][a]
            j = self._since_plan
            xa = x[a]
            feedback = bool(np.isfinite(xa).all())
            if j < len(v):
                ua = v[j] + (qp.K @ (xa - z[j]) if feedback else 0.0)
            else:
                ua = qp.K @ (xa - z[-1]) if feedback else np.zeros(qp.m)
            out[a] = self._clip(a, np.asarray(ua, dtype=float))
        return out


#: Axes whose third state is a tilt (eq. 11a-b): the terminal tilt weight applies to it.
TILT_AXES = ("x", "y")


def _tilt_weight(tube: AxisTube, mpc: MPCConfig) -> NDArray[np.float64] | None:
    """Qt of ``mpc.terminal_tilt_weight`` on the tilt state of an x or y axis tube; None otherwise."""
    w = float(mpc.terminal_tilt_weight)
    if w == 0.0 or tube.axis not in TILT_AXES or tube.A.shape[0] != 3:
        return None
    return np.diag([0.0, 0.0, w])
