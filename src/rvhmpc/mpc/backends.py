"""The backend interface of :class:`rvhmpc.mpc.fast.FastSolver` and its compiled (numba) backend.

A backend solves a list of horizon indices of one axis and returns a :class:`BackendResult`; the solver
front end turns it into :class:`rvhmpc.mpc.types.HorizonSolution` objects. Two backends exist:

* :class:`NumbaBackend` (default): the compiled kernel of :mod:`rvhmpc.mpc.step_kernel` on the packed data
  of one axis (reachability bound, stored certificates, warm-started dual active set), DAQP
  (:mod:`rvhmpc.mpc.daqp_qp`) for any horizon the kernel hands back;
* :class:`rvhmpc.mpc.daqp_backend.DaqpBackend`: numpy verification of stored active sets and DAQP.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from time import perf_counter
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.condensed import CondensedAxis
from rvhmpc.mpc.daqp_qp import DaqpHorizon, setup_daqp, solve_daqp
from rvhmpc.mpc.kernel_data import COUNT_NAMES, O_COK, build_axis_data, pack_axes
from rvhmpc.mpc.stats import SolverStats
from rvhmpc.mpc.status import HorizonStatus
from rvhmpc.mpc.types import AxisQP

__all__ = ["Backend", "BackendResult", "NumbaBackend", "stage_references"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class BackendResult:
    """Verdicts and plans of H horizons of one axis.

    Attributes
    ----------
    status : (H,) int64     :class:`HorizonStatus` codes.
    cost : (H,) float64     J of eq. (6) without gamma N (inf unless optimal).
    Z : (H, N_max+1, n)     nominal states (leading N+1 rows valid when optimal).
    U : (H, N_max, m)       nominal inputs (leading N rows valid when optimal).
    times : (H,) float64 [s]  each horizon's share of the call's wall time.
    """

    status: NDArray[np.int64]
    cost: NDArray[np.float64]
    Z: NDArray[np.float64]
    U: NDArray[np.float64]
    times: NDArray[np.float64]


class Backend(Protocol):
    """Solves horizon indices of one axis at (x, r, slope)."""

    name: str
    stats: SolverStats

    def solve(
        self,
        hs: NDArray[np.intp],
        x: NDArray[np.float64],
        rf: NDArray[np.float64],
        sf: NDArray[np.float64] | None,
    ) -> BackendResult:
        """``hs``: horizon indices N - 1; ``rf``/``sf``: flattened reference/slope ((N_max+1) n,)."""
        ...

    def reset_warm_start(self) -> None: ...

    def nbytes(self) -> int: ...


def stage_references(
    rf: NDArray[np.float64], sf: NDArray[np.float64] | None, Ns: NDArray[np.intp], n: int
) -> NDArray[np.float64]:
    """r^N_j = r_j + (N - j) s_j for each N in ``Ns``, flattened: (len(Ns), (N_max+1) n).

    Rows j > N are left as r_j + (N - j) s_j too (they never enter horizon N's problem).
    """
    if sf is None:
        return np.broadcast_to(rf, (len(Ns), rf.size))
    stage = np.repeat(np.arange(rf.size // n), n)
    return rf[None, :] + (np.asarray(Ns)[:, None] - stage[None, :]) * sf[None, :]


class NumbaBackend:
    """The compiled kernel on one axis' packed data; DAQP for the horizons it hands back.

    Counters (``stats.counts``): the kernel paths of :data:`rvhmpc.mpc.kernel_data.COUNT_NAMES` ("verified",
    "dual-active-set", "dual-infeasible", "certificate", "reach-bound", ...) and "daqp", "daqp-infeasible",
    "daqp-cold", "solver-error" for DAQP fallbacks. Stages (``stats.times``): "kernel", "daqp".
    """

    name = "numba"

    def __init__(
        self,
        qp: AxisQP,
        cond: CondensedAxis,
        reach_bound: bool = True,
        certificates: bool = True,
        iter_limit: int = 2000,
    ) -> None:
        from rvhmpc.mpc import step_kernel  # imports numba

        self._sk = step_kernel
        self.qp, self.cond = qp, cond
        self.packed = pack_axes([build_axis_data(cond, qp)], cond.N_max)
        self.reach_bound, self.certificates, self.iter_limit = reach_bound, certificates, iter_limit
        self.stats = SolverStats(("kernel", "daqp"))
        self._daqp: dict[int, DaqpHorizon] = {}
        self._Nm, self._n, self._m = cond.N_max, cond.n, cond.m
        self._zero_sf = np.zeros((cond.N_max + 1) * cond.n)

    def kernel_counts(self) -> dict[str, int]:
        return {k: int(v) for k, v in zip(COUNT_NAMES, self.packed.counts(0).tolist()) if v}

    def solve(self, hs, x, rf, sf) -> BackendResult:
        t0 = perf_counter()
        H, Nm, n, m = hs.size, self._Nm, self._n, self._m
        status = np.zeros(H, dtype=np.int64)
        cost = np.empty(H)
        Y = np.zeros((H, self.cond.D))
        Z = np.zeros((H, Nm + 1, n))
        U = np.zeros((H, Nm, m))
        pk = self.packed
        if not self.certificates:
            pk.SI[pk.hdr[0, O_COK] : pk.hdr[0, O_COK] + Nm] = 0  # forget stored certificates
        self._sk.solve_axis_packed(
            pk.hdr,
            pk.F,
            pk.IX,
            pk.SF,
            pk.SI,
            0,
            Nm,
            hs.astype(np.int64),
            x,
            rf,
            self._zero_sf if sf is None else sf,
            sf is not None,
            self.reach_bound,
            status,
            cost,
            Y,
            Z,
            U,
        )
        t1 = perf_counter()
        self.stats.add_time("kernel", t1 - t0)
        times = np.full(H, (t1 - t0) / max(H, 1))
        pend = np.flatnonzero(status == HorizonStatus.PENDING)
        for i in pend.tolist():  # rare: DAQP settles what the kernel could not
            ta = perf_counter()
            self._fallback(i, int(hs[i]), x, rf, sf, status, cost, Y, Z, U)
            times[i] += perf_counter() - ta
        if pend.size:
            self.stats.add_time("daqp", perf_counter() - t1)
        return BackendResult(status, cost, Z, U, times)

    def _fallback(self, i, h, x, rf, sf, status, cost, Y, Z, U) -> None:
        code, y = daqp_settle(self, h, x, rf, sf)
        status[i] = code
        cost[i] = np.inf
        if code < HorizonStatus.INFEASIBLE:
            Y[i, : y.size] = y
            pk = self.packed
            J = self._sk.axis_plan(
                pk.hdr,
                pk.F,
                pk.IX,
                pk.SF,
                pk.SI,
                0,
                self._Nm,
                h,
                Y[i],
                x,
                rf,
                self._zero_sf if sf is None else sf,
                sf is not None,
                Z[i : i + 1],
                U[i : i + 1],
            )
            if np.isfinite(J):
                cost[i] = J
            else:
                status[i] = HorizonStatus.ERROR
                self.stats.counts["solver-error"] += 1

    def daqp_horizon(self, h: int) -> DaqpHorizon:
        dq = self._daqp.get(h)
        if dq is None:
            dq = self._daqp[h] = setup_daqp(self.cond, h + 1, iter_limit=self.iter_limit, name=self.qp.name)
        return dq

    def reset_warm_start(self) -> None:
        """As constructed: cold kernel state, call counter 0, DAQP workspaces rebuilt on first use."""
        self.packed.reset_warm_start()
        self._daqp.clear()

    def nbytes(self) -> int:
        return self.packed.nbytes()


def daqp_settle(owner, h: int, x, rf, sf) -> tuple[int, NDArray[np.float64] | None]:
    """Solve horizon index h by DAQP for a backend or engine with ``daqp_horizon``, ``qp``, ``stats``;
    returns (status code, y or None) and counts "daqp", "daqp-infeasible", "daqp-cold", "solver-error"."""
    qp = owner.qp
    n = qp.n
    N = h + 1
    tb = qp.E_H @ x - qp.E_h
    rfN = stage_references(rf, sf, np.array([N]), n)[0]
    out = solve_daqp(owner.daqp_horizon(h), rfN, tb, rf[N * n : (N + 1) * n], x, qp.name)
    counts = owner.stats.counts
    if out.cold_retry:
        counts["daqp-cold"] += 1
    if out.optimal:
        counts["daqp"] += 1
        return int(HorizonStatus.OPTIMAL_DAQP), out.y
    if out.infeasible:
        counts["daqp-infeasible"] += 1
        return int(HorizonStatus.INFEASIBLE), None
    counts["solver-error"] += 1
    return int(HorizonStatus.ERROR), None
