"""Python side of the compiled controller step: packing, the per-step arrays, DAQP fallbacks, lazy plans.

:class:`CompiledSearch` owns the packed data of every axis (:mod:`rvhmpc.mpc.kernel_data`) and calls
:func:`rvhmpc.mpc.step_kernel.control_step` once per control step. Each step gets its own freshly
allocated result arrays (:class:`CompiledStep`), so a result stays valid after later steps; per-horizon
plans are rebuilt from the stored decision vectors only when asked for (:meth:`CompiledSearch.solution`),
and an entry the step skipped (its horizon was already proven infeasible on another axis) is solved then.

Construction loads the compiled kernels from numba's on-disk cache (compiling them the very first time)
by running one step on synthetic data, so that no compilation ever happens inside a control loop.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from time import perf_counter

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc import kernel_views as kv
from rvhmpc.mpc import step_kernel as sk
from rvhmpc.mpc.backends import daqp_settle
from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.daqp_qp import DaqpHorizon, setup_daqp
from rvhmpc.mpc.kernel_data import COUNT_NAMES, build_axis_data, pack_axes
from rvhmpc.mpc.stats import SolverStats
from rvhmpc.mpc.status import HorizonStatus, is_feasible, status_text
from rvhmpc.mpc.types import AxisQP, HorizonSolution

__all__ = ["CompiledSearch", "CompiledStep"]

logger = logging.getLogger(__name__)


def _kernel_array(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a`` as the kernels' one array type (C-contiguous, writable float64), copied only if needed: a
    read-only or strided input would otherwise select a new compiled signature (a compilation in the loop)."""
    if a.flags.c_contiguous and a.flags.writeable and a.dtype == np.float64:
        return a
    return np.array(a, dtype=np.float64, order="C")


class CompiledStep:
    """Raw outcome of one compiled step: two buffers owned by this step alone, read through views.

    Attributes
    ----------
    code : int               ``step_kernel.R_*`` outcome.
    N : int                  chosen horizon (0 if none).
    window : (int, int)      the nominal window of eq. (7g), inclusive.
    fallback, deadline_hit : bool
    n_errors : int           entries that ended in a solver error.
    has_slope : bool
    order : (n_eval,) int64  evaluated horizons in evaluation order.
    status, cost : (n_axes, N_max)    per-axis verdicts (HorizonStatus codes) and J_i (eq. 6).
    jcost : (N_max,)         gamma N + sum_i J_i of the evaluated horizons (inf if infeasible).
    Y : (n_axes, N_max, D_max)  decision vectors; Z, V : the chosen plan; U : applied inputs (n_axes, m_max).
    X, RF, SL : the step's inputs (packed).
    """

    __slots__ = (
        "N",
        "_cache",
        "_lay",
        "_n_eval",
        "_shape",
        "code",
        "deadline_hit",
        "fallback",
        "fb",
        "has_slope",
        "ib",
        "n_errors",
        "window",
    )

    def __init__(self, fb, ib, has_slope, shape, lay) -> None:
        self.fb, self.ib, self.has_slope, self._shape, self._lay = fb, ib, has_slope, shape, lay
        info = ib[lay[kv.L_INFO] : lay[kv.L_INFO] + kv.INFO_LEN].tolist()
        self.code, self.N = info[kv.I_CODE], info[kv.I_N]
        self.window = (info[kv.I_LO], info[kv.I_HI])
        self.fallback, self.deadline_hit = bool(info[kv.I_FALLBACK]), bool(info[kv.I_DEADLINE])
        self.n_errors, self._n_eval = info[kv.I_NERR], info[kv.I_NEVAL]
        self._cache = {}

    @property
    def info(self) -> NDArray[np.int64]:
        o = self._lay[kv.L_INFO]
        return self.ib[o : o + kv.INFO_LEN]

    @property
    def order(self) -> NDArray[np.int64]:
        o = self._lay[kv.L_ORD]
        return self.ib[o : o + self._n_eval]

    def _view(self, key: int, buf, shape):
        v = self._cache.get(key)
        if v is None:
            v = self._cache[key] = buf[self._lay[key] : self._lay[key + 1]].reshape(shape)
        return v

    @property
    def U(self):
        na, _, _, mmax, _ = self._shape
        return self._view(kv.L_UO, self.fb, (na, mmax))

    @property
    def Z(self):
        na, Nm, nmax, _, _ = self._shape
        return self._view(kv.L_ZC, self.fb, (na, Nm + 1, nmax))

    @property
    def V(self):
        na, Nm, _, mmax, _ = self._shape
        return self._view(kv.L_VC, self.fb, (na, Nm, mmax))

    @property
    def X(self):
        return self._view(kv.L_X, self.fb, (self._shape[0], self._shape[2]))

    @property
    def RF(self):
        return self._view(kv.L_RF, self.fb, (self._shape[0], -1))

    @property
    def SL(self):
        return self._view(kv.L_SL, self.fb, (self._shape[0], -1))

    @property
    def cost(self):
        return self._view(kv.L_COST, self.fb, self._shape[:2])

    @property
    def Y(self):
        na, Nm, _, _, Dmax = self._shape
        return self._view(kv.L_Y, self.fb, (na, Nm, Dmax))

    @property
    def jcost(self):
        return self._view(kv.L_JC, self.fb, (self._shape[1],))

    @property
    def status(self):
        return self._view(kv.L_ST, self.ib, self._shape[:2])


class _AxisFallback:
    """DAQP workspaces of one axis for the horizons the kernel hands back (built on first use)."""

    def __init__(self, qp: AxisQP, stats: SolverStats) -> None:
        self.qp, self.stats = qp, stats
        self._cond = None
        self._daqp: dict[int, DaqpHorizon] = {}

    def reset(self) -> None:
        """Drop the DAQP workspaces (and their working sets): rebuilt as new on first use."""
        self._daqp.clear()

    def daqp_horizon(self, h: int) -> DaqpHorizon:
        if self._cond is None:
            self._cond = condense(self.qp)
        if h not in self._daqp:
            self._daqp[h] = setup_daqp(self._cond, h + 1, name=self.qp.name)
        return self._daqp[h]


class CompiledSearch:
    """The whole horizon search of :class:`rvhmpc.mpc.vhmpc.RobustVHMPC` in compiled code.

    Parameters
    ----------
    qps : mapping of str -> AxisQP     (same N_max)
    u_max : mapping of str -> (m,) ndarray     bound of the applied input per axis (+inf = none).
    gamma : float
    reach_bound : bool
        Reject horizons by the interval reachability bound (:mod:`rvhmpc.mpc.reach`) before any QP work.
    """

    def __init__(
        self,
        qps: Mapping[str, AxisQP],
        u_max: Mapping[str, NDArray[np.float64]],
        gamma: float,
        reach_bound: bool = True,
    ) -> None:
        self.names = list(qps)
        self.qps = dict(qps)
        self.N_max = next(iter(qps.values())).N_max
        self.gamma = float(gamma)
        t0 = perf_counter()
        axes = [build_axis_data(condense(qp), qp, u_max[a]) for a, qp in qps.items()]
        self.packed = pack_axes(axes, self.N_max)
        self._reach = int(bool(reach_bound))
        self._n = [qp.n for qp in qps.values()]
        self._m = [qp.m for qp in qps.values()]
        self.stats = SolverStats(("kernel", "daqp"))
        self._fallback = [_AxisFallback(qp, self.stats) for qp in qps.values()]
        pk = self.packed
        self._shape = (len(self.names), self.N_max, pk.n_max, pk.m_max, pk.D_max)
        self._lay = kv.step_layout(*self._shape)
        self._bufs = [
            (np.zeros(self._lay[kv.L_FLEN]), np.zeros(self._lay[kv.L_ILEN], np.int64)) for _ in "ab"
        ]
        self._turn, self._slope = 0, [False, False]
        self._i_code = int(self._lay[kv.L_INFO]) + kv.I_CODE
        self._u_views = [CompiledStep(fb, ib, False, self._shape, self._lay).U for fb, ib in self._bufs]
        self.build_time = perf_counter() - t0
        t1 = perf_counter()
        self.warm_up()
        self.warm_up_time = perf_counter() - t1
        logger.debug(
            "compiled search: data %.0f ms, kernel load %.0f ms",
            1e3 * self.build_time,
            1e3 * self.warm_up_time,
        )

    # ------------------------------------------------------------------ the step
    def warm_up(self) -> None:
        """Load (or compile) every kernel the step uses, then restore a cold warm-start state."""
        pk, Nm = self.packed, self.N_max
        xs = [np.zeros(n) for n in self._n]
        rs = [np.zeros((Nm + 1, n)) for n in self._n]
        for slope in (None, [np.zeros((Nm + 1, n)) for n in self._n]):
            rec = self.run(xs, rs, slope, None, None, 0)
            for a in range(len(self.names)):
                for N in rec.order[:2].tolist():
                    self.solution(rec, a, int(N))
                rec.status[a, Nm - 1] = HorizonStatus.SKIPPED  # the on-request solve of a skipped entry
                self.entry(rec, a, Nm)
        self._ticks0 = pk.ticks()  # a fresh search's call counters (restored by reset_warm_start)
        self.reset_warm_start()
        pk.SI[:] = np.where(self._count_mask(), 0, pk.SI)

    def _count_mask(self) -> NDArray[np.bool_]:
        mask = np.zeros(self.packed.SI.size, dtype=bool)
        for a in range(len(self.names)):
            o = int(self.packed.hdr[a, kv.kd.O_CNT])
            mask[o : o + len(COUNT_NAMES) + 1] = True  # counters and the iteration count that follows
        return mask

    def run(
        self,
        xs: Sequence[NDArray],
        rs: Sequence[NDArray],
        slopes: Sequence[NDArray] | None,
        n_prev: int | None,
        dN: int | None,
        deadline_ns: int,
    ) -> CompiledStep:
        """One step at states ``xs`` and references ``rs`` (per axis, in axis order; shapes checked by the
        caller). ``deadline_ns``: absolute CLOCK_MONOTONIC time [ns], 0 = none."""
        pk, lay, Nm = self.packed, self._lay, self.N_max
        fb = np.zeros(lay[kv.L_FLEN])
        ib = np.zeros(lay[kv.L_ILEN], dtype=np.int64)
        ctl = lay[kv.L_CTL]
        ib[ctl : ctl + kv.CTL_LEN] = (n_prev or 0, -1 if dN is None else dN, deadline_ns, self._reach, 1)
        c = _kernel_array
        xs = tuple(c(x) for x in xs)
        rs = tuple(c(r) for r in rs)
        has_slope = slopes is not None
        ss = tuple(c(s) for s in slopes) if has_slope else rs
        t0 = perf_counter()
        sk.control_step(pk.hdr, pk.F, pk.IX, pk.SF, pk.SI, Nm, lay, fb, ib, xs, rs, ss, has_slope, self.gamma)
        rec = CompiledStep(fb, ib, has_slope, self._shape, lay)
        while rec.code == sk.R_NEED_DAQP:  # rare: DAQP settles what the kernel could not
            t1 = perf_counter()
            self._settle_by_daqp(
                int(rec.info[kv.I_PEND_AXIS]),
                int(rec.info[kv.I_PEND_H]),
                rec.X,
                rec.RF,
                rec.SL,
                has_slope,
                rec.status,
                rec.cost,
                rec.Y,
            )
            self.stats.add_time("daqp", perf_counter() - t1)
            sk.control_step(
                pk.hdr, pk.F, pk.IX, pk.SF, pk.SI, Nm, lay, fb, ib, xs, rs, ss, has_slope, self.gamma
            )
            rec = CompiledStep(fb, ib, has_slope, self._shape, lay)
        self.stats.add_time("kernel", perf_counter() - t0)
        return rec

    def run_into(
        self,
        xs: Sequence[NDArray],
        rs: Sequence[NDArray],
        slopes: Sequence[NDArray] | None,
        n_prev: int | None,
        dN: int | None,
        deadline_ns: int,
    ) -> int:
        """:meth:`run` into this search's own buffers instead of new ones; returns the buffer set used
        (read it with :meth:`outcome`, :meth:`inputs`, :meth:`record`). The two sets are used in turn, so a
        step's buffers stay valid until the next call but one. For
        :meth:`rvhmpc.mpc.vhmpc.RobustVHMPC.step_into`; the results are those of :meth:`run` bit for bit
        (the buffers are cleared first)."""
        pk, lay, Nm = self.packed, self._lay, self.N_max
        self._turn = turn = self._turn ^ 1
        fb, ib = self._bufs[turn]
        fb.fill(0.0)
        ib.fill(0)
        ctl = lay[kv.L_CTL]
        ib[ctl] = n_prev or 0
        ib[ctl + 1] = -1 if dN is None else dN
        ib[ctl + 2] = deadline_ns
        ib[ctl + 3] = self._reach
        ib[ctl + 4] = 1
        c = _kernel_array
        xs = tuple(map(c, xs))
        rs = tuple(map(c, rs))
        has_slope = slopes is not None
        ss = tuple(map(c, slopes)) if has_slope else rs
        self._slope[turn] = has_slope
        t0 = perf_counter()
        sk.control_step(pk.hdr, pk.F, pk.IX, pk.SF, pk.SI, Nm, lay, fb, ib, xs, rs, ss, has_slope, self.gamma)
        self.stats.add_time("kernel", perf_counter() - t0)
        if ib[self._i_code] == sk.R_NEED_DAQP:  # rare: DAQP settles the pending entries (same buffers)
            self._resume(fb, ib, xs, rs, ss, has_slope)
        return turn

    def outcome(self, turn: int) -> tuple[int, int]:
        """(``step_kernel.R_*`` code, N*) of the step in buffer set ``turn`` of :meth:`run_into`."""
        ib, i = self._bufs[turn][1], self._i_code
        return int(ib[i]), int(ib[i - kv.I_CODE + kv.I_N])

    def inputs(self, turn: int) -> NDArray[np.float64]:
        """(n_axes, m_max) view of the applied inputs in buffer set ``turn`` of :meth:`run_into`."""
        return self._u_views[turn]

    def record(self, turn: int) -> CompiledStep:
        """The :class:`CompiledStep` over buffer set ``turn`` of :meth:`run_into` (valid as the buffers)."""
        fb, ib = self._bufs[turn]
        return CompiledStep(fb, ib, self._slope[turn], self._shape, self._lay)

    def _resume(self, fb, ib, xs, rs, ss, has_slope) -> None:
        """Settle by DAQP what the kernel handed back, and call it again, until the step is done."""
        pk, lay, Nm = self.packed, self._lay, self.N_max
        rec = CompiledStep(fb, ib, has_slope, self._shape, lay)
        while rec.code == sk.R_NEED_DAQP:
            t1 = perf_counter()
            self._settle_by_daqp(
                int(rec.info[kv.I_PEND_AXIS]),
                int(rec.info[kv.I_PEND_H]),
                rec.X,
                rec.RF,
                rec.SL,
                has_slope,
                rec.status,
                rec.cost,
                rec.Y,
            )
            t2 = perf_counter()
            self.stats.add_time("daqp", t2 - t1)
            sk.control_step(
                pk.hdr, pk.F, pk.IX, pk.SF, pk.SI, Nm, lay, fb, ib, xs, rs, ss, has_slope, self.gamma
            )
            self.stats.add_time("kernel", perf_counter() - t2)
            rec = CompiledStep(fb, ib, has_slope, self._shape, lay)

    def _settle_by_daqp(self, a, h, X, RF, SF, has_slope, status, cost, Y) -> None:
        n, Nm = self._n[a], self.N_max
        x, rf = X[a, :n], RF[a, : (Nm + 1) * n]
        sf = SF[a, : (Nm + 1) * n] if has_slope else None
        code, y = daqp_settle(self._fallback[a], h, x, rf, sf)
        status[a, h] = code
        if is_feasible(code):
            Y[a, h, : y.size] = y
            J = self._plan(a, h, Y[a, h], x, rf, SF[a, : (Nm + 1) * n], has_slope)[2]
            if math.isfinite(J):
                cost[a, h] = J
                return
            status[a, h] = HorizonStatus.ERROR
            self.stats.counts["solver-error"] += 1
        cost[a, h] = math.inf

    def _plan(self, a, h, y, x, rf, sf, has_slope):
        pk, Nm, n, m = self.packed, self.N_max, self._n[a], self._m[a]
        Z = np.zeros((1, Nm + 1, n))
        U = np.zeros((1, Nm, m))
        J = sk.axis_plan(pk.hdr, pk.F, pk.IX, pk.SF, pk.SI, a, Nm, h, y, x, rf, sf, has_slope, Z, U)
        return Z[0, : h + 2], U[0, : h + 1], float(J)

    # ------------------------------------------------------------------ lazy access
    def entry(self, rec: CompiledStep, a: int, N: int) -> tuple[int, float]:
        """(status code, J_i) of axis ``a`` at horizon N; a skipped entry is solved now (and recorded)."""
        h = N - 1
        if rec.status[a, h] == HorizonStatus.SKIPPED:
            pk, Nm, n = self.packed, self.N_max, self._n[a]
            st = np.zeros(1, dtype=np.int64)
            J = np.full(1, math.inf)
            Y = np.zeros((1, int(pk.hdr[a, kv.kd.H_D])))
            Z = np.zeros((1, Nm + 1, n))
            U = np.zeros((1, Nm, self._m[a]))
            sk.solve_axis_packed(
                pk.hdr,
                pk.F,
                pk.IX,
                pk.SF,
                pk.SI,
                a,
                Nm,
                np.array([h], dtype=np.int64),
                rec.X[a, :n],
                rec.RF[a, : (Nm + 1) * n],
                rec.SL[a, : (Nm + 1) * n],
                rec.has_slope,
                bool(self._reach),
                st,
                J,
                Y,
                Z,
                U,
            )
            if st[0] == HorizonStatus.PENDING:
                self._settle_by_daqp(a, h, rec.X, rec.RF, rec.SL, rec.has_slope, rec.status, rec.cost, rec.Y)
            else:
                rec.Y[a, h, : Y.shape[1]] = Y[0]
                rec.status[a, h] = st[0]
                rec.cost[a, h] = J[0]
        return int(rec.status[a, h]), float(rec.cost[a, h])

    def solution(self, rec: CompiledStep, a: int, N: int) -> HorizonSolution:
        """The :class:`HorizonSolution` of axis ``a`` at horizon N of step ``rec`` (built on request)."""
        code, J = self.entry(rec, a, N)
        if not is_feasible(code):
            return HorizonSolution(N, False, math.inf, None, None, status_text(code))
        Nm, n = self.N_max, self._n[a]
        z, v, _ = self._plan(
            a,
            N - 1,
            rec.Y[a, N - 1],
            rec.X[a, :n],
            rec.RF[a, : (Nm + 1) * n],
            rec.SL[a, : (Nm + 1) * n],
            rec.has_slope,
        )
        return HorizonSolution(N, True, J, z, v, status_text(code))

    def counts(self) -> dict[str, Counter]:
        """Path counters per axis (kernel paths and DAQP fallbacks) since construction."""
        out = {}
        for a, name in enumerate(self.names):
            c = Counter({k: int(v) for k, v in zip(COUNT_NAMES, self.packed.counts(a).tolist()) if v})
            out[name] = c
        out["daqp"] = Counter(self.stats.counts)
        return out

    def reset_warm_start(self) -> None:
        """Forget every warm start (active sets, factors, certificates, DAQP working sets): the next steps
        are bit for bit those of a freshly constructed search. Counters and timers are kept."""
        self.packed.reset_warm_start(self._ticks0)
        for fb in self._fallback:
            fb.reset()

    def nbytes(self) -> int:
        """Bytes of the packed offline data and warm-start state of every axis."""
        return self.packed.nbytes()
