"""One horizon's condensed QP as a persistent DAQP workspace (fallback of the compiled kernel, and the
solver of the "daqp" backend).

Variables y = [z_0, v_0, ..., v_{N-1}] (see :mod:`rvhmpc.mpc.condensed`); DAQP's simple bounds carry the
box rows of z_0 and v, general rows carry the tube (eq. 7b), the state boxes of z_1..z_{N-1} and the terminal
equality z_N = r_N (eq. 7f, DAQP sense 5 = equality). The Hessian is H_N, with the tube-offset block 2 Qe
when the axis has one (:mod:`rvhmpc.mpc.condensed`); f then gains -2 Qe x on z_0. Only f and the
x/r-dependent bounds change online, so DAQP restarts from its own last working set.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.condensed import CondensedAxis
from rvhmpc.mpc.tolerances import DAQP_PRIMAL_TOL

__all__ = ["DaqpHorizon", "DaqpOutcome", "setup_daqp", "solve_daqp"]

logger = logging.getLogger(__name__)

#: DAQP exit flags.
DAQP_OPTIMAL = 1
DAQP_INFEASIBLE = -1
_EQUALITY = 5


@dataclass
class DaqpHorizon:
    """Persistent DAQP workspace and its mutable bound vectors for one horizon."""

    N: int
    model: daqp.Model
    bu: NDArray[np.float64]
    bl: NDArray[np.float64]
    sense: NDArray[np.int32]
    tube_sl: slice
    eq_sl: slice
    to_vals: NDArray[np.intp]  # DAQP constraint index -> value-vector index (-1 for equality rows)
    n_ineq: int  # constraints before the equality rows
    PhiQm2: NDArray[np.float64]  # -2 [Phi_0'Q, ..., Phi_N'Q] restricted to (d_N, (N+1) n)
    Qem2: NDArray[np.float64] | None = None  # -2 Qe (n, n): f[:n] += Qem2 @ x; None without the term


@dataclass(frozen=True)
class DaqpOutcome:
    """Result of :func:`solve_daqp`: ``flag`` is DAQP's exit flag after at most one cold retry."""

    flag: int
    y: NDArray[np.float64] | None
    lam: NDArray[np.float64] | None
    cold_retry: bool

    @property
    def optimal(self) -> bool:
        return self.flag == DAQP_OPTIMAL and self.y is not None

    @property
    def infeasible(self) -> bool:
        return self.flag == DAQP_INFEASIBLE


def setup_daqp(
    c: CondensedAxis, N: int, primal_tol: float = DAQP_PRIMAL_TOL, iter_limit: int = 2000, name: str = ""
) -> DaqpHorizon:
    """Condensed QP of horizon N in DAQP form (simple bounds on y, tube/box/terminal rows)."""
    n, m = c.n, c.m
    d = n + N * m
    lo_c, hi_c = c.lo_common, c.hi_common
    rows, bl, bu, to_vals = [], [], [], []
    simple_idx = np.r_[np.arange(n), c.voff + np.arange(N * m)]  # z_0 and v_0..v_{N-1}
    sbl, sbu = lo_c[simple_idx], hi_c[simple_idx]
    for k in range(c.p):
        rows.append(c.Mv[c.toff + k, :d])
        bl.append(-np.inf)
        bu.append(np.inf)
        to_vals.append(c.toff + k)
    for j in range(1, N):
        for i in range(n):
            k = j * n + i
            if np.isfinite(lo_c[k]) or np.isfinite(hi_c[k]):
                rows.append(c.Mv[k, :d])
                bl.append(lo_c[k])
                bu.append(hi_c[k])
                to_vals.append(k)
    eq_start = d + len(rows)
    for i in range(n):
        rows.append(c.Phi[N, i, :d])
        bl.append(0.0)
        bu.append(0.0)
        to_vals.append(-1)
    A = np.ascontiguousarray(np.array(rows))
    bu_all = np.r_[sbu, np.array(bu)].astype(float)
    bl_all = np.r_[sbl, np.array(bl)].astype(float)
    sense = np.zeros(bu_all.size, dtype=np.int32)
    sense[eq_start : eq_start + n] = _EQUALITY
    model = daqp.Model()
    Hn = np.array(c.H[N - 1, :d, :d], order="C")  # DAQP needs writable buffers
    flag, _ = model.setup(Hn, np.zeros(d), A, bu_all, bl_all, sense)
    if flag < 0:
        raise RuntimeError(f"axis {name!r}, N={N}: DAQP setup failed with exit flag {flag}")
    model.settings = {"primal_tol": primal_tol, "eps_prox": 0.0, "iter_limit": iter_limit}
    return DaqpHorizon(
        N=N,
        model=model,
        bu=bu_all,
        bl=bl_all,
        sense=sense,
        tube_sl=slice(d, d + c.p),
        eq_sl=slice(eq_start, eq_start + n),
        to_vals=np.r_[np.arange(n), c.voff + np.arange(N * m), np.array(to_vals)].astype(np.intp),
        n_ineq=int(eq_start),
        PhiQm2=np.ascontiguousarray(-2.0 * c.phiq(N)[:d]),
        Qem2=np.ascontiguousarray(-2.0 * c.Qe) if c.has_qe else None,
    )


def solve_daqp(
    dq: DaqpHorizon,
    rfN: NDArray[np.float64],
    tb: NDArray[np.float64],
    rN: NDArray[np.float64],
    x: NDArray[np.float64] | None = None,
    name: str = "",
) -> DaqpOutcome:
    """Solve with f_N = -2 sum_{j<=N} Phi_j'Q_j r^N_j (- 2 [Qe x; 0] with the tube-offset term), tube offsets
    ``tb`` = E_H x - E_h and terminal r_N.

    ``x`` (n,), the measured state, is needed when the horizon has the tube-offset term (ValueError
    naming ``x`` otherwise).

    A flag other than optimal/infeasible triggers one cold solve (DAQP's working set reset); the outcome
    says which flag the last solve returned. A non-finite "optimal" plan is returned as flag 0.
    """
    dq.bl[dq.tube_sl] = tb
    dq.bu[dq.eq_sl] = rN
    dq.bl[dq.eq_sl] = rN
    f = dq.PhiQm2 @ rfN[: dq.PhiQm2.shape[1]]
    if dq.Qem2 is not None:
        if x is None:
            raise ValueError(f"x: axis {name!r} has a tube-offset weight; solve_daqp needs the state")
        f[: dq.Qem2.shape[0]] += dq.Qem2 @ x
    dq.model.update(f=f, bupper=dq.bu, blower=dq.bl)
    y, _, flag, info = dq.model.solve()
    cold = False
    if flag not in (DAQP_OPTIMAL, DAQP_INFEASIBLE):
        logger.debug("axis %s N=%d: DAQP exit flag %d, retrying cold", name, dq.N, flag)
        cold = True
        dq.model.update(sense=dq.sense)
        y, _, flag, info = dq.model.solve()
    if flag == DAQP_OPTIMAL and math.isfinite(float(np.sum(y))):
        return DaqpOutcome(DAQP_OPTIMAL, np.array(y), np.array(info["lam"]), cold)
    dq.model.update(sense=dq.sense)  # a stale working set is a poor start for the next solve
    if flag == DAQP_INFEASIBLE:
        return DaqpOutcome(DAQP_INFEASIBLE, None, None, cold)
    logger.warning("axis %s N=%d: DAQP failed with exit flag %d (cold retry too)", name, dq.N, flag)
    return DaqpOutcome(0 if flag == DAQP_OPTIMAL else int(flag), None, None, cold)
