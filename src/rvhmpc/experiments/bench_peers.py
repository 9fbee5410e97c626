"""The peers of ``rvhmpc bench`` (:mod:`rvhmpc.experiments.bench`): a warm-started DAQP loop, the cvxpy
baseline, the optional acados row, and the fresh-process first-step probe."""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.daqp_qp import DAQP_OPTIMAL, setup_daqp
from rvhmpc.mpc.reference import check_inputs
from rvhmpc.mpc.types import AxisQP, HorizonSolution

__all__ = ["CvxpySolver", "DaqpLoop", "acados_note", "first_step_probe"]


class DaqpLoop:
    """The whole controller step as a careful Python loop over warm-started DAQP models.

    One persistent ``daqp.Model`` per axis and horizon holds the condensed QP of eq. (6)-(7) (the same
    data as the fast layer); per step only f and the x/r-dependent bounds are updated, so DAQP restarts
    from its last working set. The cost is DAQP's objective plus the constant sum_j r_j'Q r_j; the pick is
    eq. (13) and the input eq. (3), clipped to U.
    """

    def __init__(
        self, qps: Mapping[str, AxisQP], gamma: float, u_max: Mapping[str, NDArray[np.float64]]
    ) -> None:
        self.qps, self.gamma, self.u_max = dict(qps), float(gamma), u_max
        self.models = {}
        for a, qp in qps.items():
            c = condense(qp)
            self.models[a] = {N: setup_daqp(c, N, name=a) for N in range(1, qp.N_max + 1)}

    def step(
        self, x: Mapping[str, NDArray], r: Mapping[str, NDArray], horizons: Sequence[int]
    ) -> tuple[int, dict[str, NDArray]]:
        """Solve ``horizons`` on every axis, pick N (eq. 13) and compute u; returns (N, u) (N = 0: none)."""
        total = {N: self.gamma * N for N in horizons}
        plans = {}
        for a, qp in self.qps.items():
            n = qp.n
            tb = qp.E_H @ x[a] - qp.E_h
            rr = np.asarray(r[a])[: qp.N_max + 1]
            rf = rr.reshape(-1)
            for N in horizons:
                dq = self.models[a][N]
                dq.bl[dq.tube_sl] = tb
                dq.bu[dq.eq_sl] = dq.bl[dq.eq_sl] = rr[N]
                dq.model.update(f=dq.PhiQm2 @ rf[: (N + 1) * n], bupper=dq.bu, blower=dq.bl)
                y, fval, flag, _ = dq.model.solve()
                if flag != DAQP_OPTIMAL:
                    total[N] = math.inf
                    continue
                const = float(np.einsum("ij,jk,ik->", rr[: N + 1], qp.Q, rr[: N + 1]))
                if qp.has_terminal_phase:  # the stages max(0, N - Nt) .. N - 1 weigh Q + Qt
                    rt = rr[max(0, N - qp.Nt) : N]
                    const += float(np.einsum("ij,jk,ik->", rt, qp.Qt, rt))
                total[N] += fval + const
                plans[a, N] = y
        feasible = [N for N in horizons if math.isfinite(total[N])]
        if not feasible:
            return 0, {}
        N = min(feasible, key=lambda M: (total[M], M))
        u = {}
        for a, qp in self.qps.items():
            y = plans[a, N]
            u[a] = np.clip(y[qp.n : qp.n + qp.m] + qp.K @ (x[a] - y[: qp.n]), -self.u_max[a], self.u_max[a])
        return N, u


class CvxpySolver:
    """The naive baseline: cvxpy + OSQP, one parametrised problem per horizon, built on first use."""

    def __init__(self, qp: AxisQP, solver: str = "OSQP") -> None:
        self.qp = qp
        self.solver = solver
        self._problems: dict[int, tuple] = {}

    def _build(self, N: int) -> tuple:
        import cvxpy as cp

        qp = self.qp
        n, m = qp.n, qp.m
        x = cp.Parameter(n)
        r = cp.Parameter((N + 1, n))
        z = cp.Variable((N + 1, n))
        v = cp.Variable((N, m))
        Lq = np.linalg.cholesky(qp.Q + 1e-12 * np.eye(n))
        Lr = np.linalg.cholesky(qp.R)
        cons = [qp.E_H @ x - qp.E_H @ z[0] <= qp.E_h, z[N] == r[N]]
        cons.append(z[1:].T == qp.A @ z[:-1].T + qp.B @ v.T)
        fin = np.isfinite(qp.z_hi)
        if fin.any():
            idx = np.flatnonzero(fin)
            cons += [
                z[:-1, idx] <= np.tile(qp.z_hi[idx], (N, 1)),
                z[:-1, idx] >= np.tile(qp.z_lo[idx], (N, 1)),
            ]
        cons += [v <= np.tile(qp.v_hi, (N, 1)), v >= np.tile(qp.v_lo, (N, 1))]
        cost = cp.sum_squares((z - r) @ Lq) + cp.sum_squares(v @ Lr)
        return cp.Problem(cp.Minimize(cost), cons), x, r, z, v

    def solve(
        self, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int]
    ) -> list[HorizonSolution]:
        x, r, hs = check_inputs(self.qp, x, r, horizons)
        out = []
        for N in hs:
            if N not in self._problems:
                self._problems[N] = self._build(N)
            prob, xp, rp, z, v = self._problems[N]
            xp.value, rp.value = x, r[: N + 1]
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():  # OSQP's "inaccurate" is part of what this baseline is
                    warnings.simplefilter("ignore", UserWarning)
                    prob.solve(solver=self.solver, warm_start=True)
                status = prob.status
            except Exception as exc:  # noqa: BLE001  (a naive user's code would see any error as a failure)
                status = f"error: {exc}"
            dt = time.perf_counter() - t0
            if status in ("optimal", "optimal_inaccurate") and z.value is not None:
                out.append(HorizonSolution(N, True, float(prob.value), z.value, v.value, status, dt))
            else:
                out.append(HorizonSolution(N, False, float("inf"), None, None, str(status), dt))
        return out


def acados_note() -> str:
    """Why the acados row is absent ("" if acados_template is importable: the row is then still not
    implemented for the variable-horizon problem, and the note says so)."""
    try:
        import acados_template  # noqa: F401
    except ImportError:
        return (
            "acados row skipped: acados_template is not importable (it needs the acados C library, "
            "which PyPI does not ship; see docs/bench.md)"
        )
    return "acados is importable, but its row is not implemented yet (one OCP per horizon, see docs/bench.md)"


def first_step_probe() -> None:
    """Run in a fresh process by the bench; prints one JSON line with

    - ``first_ms``: the first step of the first controller of this process (kernels just loaded);
    - ``warm_ms``: the first step of a new controller in the now warm process (median of 5; the same
      search from cold warm starts, so the ratio isolates what a fresh process adds -- compilation would);
    - ``resolve_ms``: the same step again after ``reset()`` (warm starts kept; median of 30);
    - ``construct_s``: construction of the first controller (loads the compiled kernels).
    """
    t_start = time.perf_counter()
    from rvhmpc.config import load_config
    from rvhmpc.mpc.vhmpc import RobustVHMPC
    from rvhmpc.tube import cached_tubes

    with open(os.environ["RVHMPC_BENCH_INPUT"]) as fh:
        spec = json.load(fh)
    cfg = load_config(spec["config"])
    tubes = cached_tubes(cfg)
    x = {a: np.array(v) for a, v in spec["x"].items()}
    r = {a: np.array(v) for a, v in spec["r"].items()}
    t0 = time.perf_counter()
    ctl = RobustVHMPC.from_tubes(tubes, cfg.mpc)
    t1 = time.perf_counter()
    first = ctl.step(x, r).solve_time
    again = []
    for _ in range(30):
        ctl.reset()
        again.append(ctl.step(x, r).solve_time)
    fresh = [RobustVHMPC.from_tubes(tubes, cfg.mpc).step(x, r).solve_time for _ in range(5)]
    print(
        json.dumps(
            {
                "first_ms": 1e3 * first,
                "warm_ms": 1e3 * float(np.median(fresh)),
                "resolve_ms": 1e3 * float(np.median(again)),
                "construct_s": t1 - t0,
                "import_and_tubes_s": t0 - t_start,
            }
        )
    )
