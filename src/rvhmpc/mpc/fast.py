"""Fast exact per-horizon solver: batched active-set verification over all horizons, DAQP for the rest.

Implements :class:`rvhmpc.mpc.types.HorizonSolver` for the condensed problem of
:mod:`rvhmpc.mpc.condensed` (eq. 6-7 with the dynamics eliminated). Every returned plan is the exact
optimum of the convex QP, certified by its KKT conditions or by DAQP, and every "infeasible" is proven
(DAQP's infeasible exit flag or a Farkas certificate); nothing is approximated or guessed.

Two backends (``FastSolverSettings.backend``):

* **"numba" (default).** All requested horizons of the axis are solved in ONE call of the compiled kernel
  :func:`rvhmpc.mpc.kernels.solve_axis`: a Goldfarb-Idnani dual active-set method on the condensed QP with
  the terminal equality (eq. 7f) eliminated by a null-space basis, warm-started from each horizon's last
  active set and factorisation, every optimum KKT-verified and every infeasibility proven by a Farkas
  certificate built from the dual ray (certificates are stored and re-checked at later calls). A horizon
  the kernel cannot settle (iteration limit, failed verification, inconclusive certificate -- after a cold
  retry) is solved by the DAQP path below (step 3), so no verdict ever rests on an unverified iterate.
  numba is imported lazily; the kernels compile on first use and are cached on disk (``cache=True``).
* **"daqp".** The numpy/DAQP algorithm below (also used when numba cannot be imported).

Algorithm of one call of the "daqp" backend (candidate horizons stacked along a leading axis):

1. **Infeasibility certificates.** A horizon that DAQP found infeasible at two consecutive calls gets a
   Farkas certificate (lambda >= 0, nu) with lambda' G + nu' C = rho ~ 0 (G: one-sided inequality rows,
   C: terminal rows). It proves the horizon infeasible again iff
   lambda' c(x) + nu' r_N + |rho|' ybound(x) < 0 -- a dot product per horizon (``_cert_margin``); the
   |rho| term makes the proof rigorous despite rounding (|y| is bounded on the feasible set through the
   tube and the input box). A certificate that no longer proves anything sends the horizon on.
2. **Guess and verify (batched, when more than ``direct_max`` horizons are pending).** The
   equality-constrained optimum y0_N = G_N r_flat of all horizons is one matrix product (G_N comes from
   the KKT system [H_N, C_N'; C_N, 0] solved offline, see :func:`condense`). Each horizon keeps its last
   optimal active set W (rows of the value vector with a side) and the matrices K = (A_W P A_W')^{-1},
   P A_W' of that set. The KKT point with W active is y = y0 - P A_W' mu, mu = K (A_W y0 - b_W); it is the
   QP optimum iff it is primal feasible, the rows of W sit at their bounds and the multipliers have the
   right sign (``TOL_PRIMAL``, ``TOL_DUAL``). W = {} yields the "unconstrained-optimal" plans.
3. **DAQP.** Every horizon still open is solved by DAQP in one persistent ``daqp.Model`` per horizon:
   only f and the x/r-dependent bounds change, so DAQP restarts from its own last working set (its
   warm start). Exit flag 1 is optimal (its active set becomes the horizon's W for step 2), -1 is
   infeasible; any other flag triggers one cold solve and then status "solver-error" (feasible=False).

Costs are evaluated from the plan, sum ||z_j - r_j||_Q^2 + ||v_j||_R^2, not from the QP value, so they
carry no cancellation error. Batched primal-dual active-set rounds and a DAQP warm start from the
one-step time-shifted active set were tried and measured slower on the replayed landing sequences of
``benchmarks/bench_fast_solver.py`` (numpy's per-call overhead exceeds the DAQP iterations they save).
"""

from __future__ import annotations

import importlib
import logging
import math
from collections import Counter
from dataclasses import dataclass
from time import perf_counter
from typing import Sequence

import daqp
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.types import AxisQP, HorizonSolution

__all__ = ["FastSolver", "FastSolverSettings"]

logger = logging.getLogger(__name__)

#: Absolute primal tolerance of the KKT verification (constraint violation, and distance of an active row
#: from its bound), in the units of the constrained quantity.
TOL_PRIMAL = 1e-9
#: Multiplier sign tolerance, relative to 1 + max |mu| of the horizon.
TOL_DUAL = 1e-9
#: A Farkas certificate proves infeasibility only if its margin is below -TOL_CERT * (1 + scale).
TOL_CERT = 1e-9
#: DAQP exit flags.
DAQP_OPTIMAL = 1
DAQP_INFEASIBLE = -1

_ST_PENDING, _ST_UNCONSTRAINED, _ST_VERIFIED, _ST_DAQP, _ST_INFEASIBLE, _ST_ERROR = range(6)
_STATUS_TEXT = {
    _ST_UNCONSTRAINED: "unconstrained-optimal",
    _ST_VERIFIED: "optimal",
    _ST_DAQP: "optimal",
    _ST_INFEASIBLE: "infeasible",
    _ST_ERROR: "solver-error",
}
_HORIZON_CACHE_SIZE = 256


@dataclass(frozen=True)
class FastSolverSettings:
    """Tuning of :class:`FastSolver` (none of it changes the answer, only how fast it is found).

    Attributes
    ----------
    backend : {"numba", "daqp"}
        "numba": every requested horizon of the axis is solved in one call of the compiled Goldfarb-Idnani
        kernel :func:`rvhmpc.mpc.kernels.solve_axis` (warm-started from each horizon's last active set,
        KKT-verified, infeasibility proven by a Farkas certificate); a horizon it cannot settle is solved
        by the DAQP path. Falls back to "daqp" (with a warning) if numba cannot be imported. "daqp": the
        numpy/DAQP path described in the module docstring.
    direct_max : int
        With at most this many horizons to solve (after certificates), skip the batched check and warm
        start DAQP directly (from its own last working set).
    certificates : bool
        Keep and re-check Farkas certificates of infeasible horizons (numba backend: certificates found by
        the dual method are re-checked at later calls only if True). A certificate is computed when DAQP
        finds a horizon infeasible that was already infeasible at the previous call.
    daqp_primal_tol : float
        DAQP ``primal_tol`` (its default 1e-6 is too loose for 1e-9 agreement).
    daqp_iter_limit : int
        DAQP ``iter_limit``.
    """

    backend: str = "numba"
    direct_max: int = 4
    certificates: bool = True
    daqp_primal_tol: float = 1e-10
    daqp_iter_limit: int = 2000


@dataclass
class _DaqpHorizon:
    """Persistent DAQP workspace and its mutable data for one horizon."""

    model: daqp.Model
    bu: NDArray[np.float64]
    bl: NDArray[np.float64]
    sense: NDArray[np.int32]
    tube_sl: slice
    eq_sl: slice
    to_vals: NDArray[np.intp]  # DAQP constraint index -> value-vector index (-1 for equality rows)
    n_ineq: int  # constraints before the (last) equality rows


class FastSolver:
    """Exact per-horizon solver of one axis (see the module docstring for the algorithm).

    Parameters
    ----------
    qp : AxisQP
    settings : FastSolverSettings, optional

    Attributes
    ----------
    qp : AxisQP
    cond : rvhmpc.mpc.condensed.CondensedAxis
        Offline condensed data.
    counts : collections.Counter
        How horizons were settled since the last :meth:`reset_stats` (see the property's docstring).
    times : dict[str, float]
        Cumulative wall time [s] per stage since the last :meth:`reset_stats`: "prep" (input checks),
        "certificate" (certificate checks), "build" (y0 and new K, P A_W'), "verify", "daqp" (DAQP solves,
        including "certgen", the computation of new certificates) and "output" (costs, result objects).
        Numba backend: "prep", "kernel" (the compiled call: all horizons, plans and costs), "daqp"
        (fallback horizons), "certgen" (unused) and "output" (result objects).

    Notes
    -----
    Warm starts are per horizon and persist across calls (active sets, DAQP working sets and infeasibility
    certificates); they change only speed, never the result. A solver instance is not thread safe.
    """

    def __init__(self, qp: AxisQP, settings: FastSolverSettings | None = None) -> None:
        self.qp = qp
        self.settings = settings or FastSolverSettings()
        c = condense(qp)
        self.cond = c
        n, m, Nm, D, L1 = c.n, c.m, c.N_max, c.D, c.L1
        self._n, self._m, self._Nm, self._D, self._L1 = n, m, Nm, D, L1
        self._nr = (Nm + 1) * n
        self._toff, self._dummy = c.toff, c.dummy
        self._EH = np.ascontiguousarray(qp.E_H, dtype=float)
        self._Eh = np.asarray(qp.E_h, dtype=float).reshape(-1)
        self._Lq = np.linalg.cholesky(0.5 * (qp.Q + np.transpose(qp.Q)))  # x'Qx = ||x @ Lq||^2
        self._Lr = np.linalg.cholesky(0.5 * (qp.R + np.transpose(qp.R)))
        self._G, self._P, self._Mv, self._MvT = c.G, c.P, c.Mv, c.MvT
        self._PhiQm2 = -2.0 * c.PhiQ
        self._ar = np.arange(Nm * m + 1)
        self._rowoff: dict[int, NDArray[np.intp]] = {}
        self._lo = np.array(c.lo)  # writable copies: tube entries set per call
        self._hi = np.array(c.hi)
        self._bnd2 = np.concatenate([c.lo_common, c.hi_common])  # lower | upper bound of each row
        stage = np.repeat(np.arange(Nm + 1), n)
        self._zmask = (stage[None, :] <= np.arange(1, Nm + 1)[:, None]).astype(float)  # (Nm, nr): j <= N
        vstage = np.repeat(np.arange(Nm), m)
        self._umask = (vstage[None, :] < np.arange(1, Nm + 1)[:, None]).astype(float)  # (Nm, Nm m): i < N
        self._cap = np.arange(1, Nm + 1) * m  # LICQ bound on |W| (d_N minus n equality rows)

        # Warm-start state per horizon (index N - 1).
        self._Wc = Wc = Nm * m
        self._w_cnt = np.zeros(Nm, dtype=np.intp)
        self._w_idx = np.full((Nm, Wc), c.dummy, dtype=np.intp)
        self._w_side = np.ones((Nm, Wc))
        self._w_bidx = np.full((Nm, Wc), c.dummy, dtype=np.intp)
        self._K = np.zeros((Nm, Wc, Wc))
        self._PAt = np.zeros((Nm, D, Wc))
        self._ext = np.zeros(Nm, dtype=np.intp)  # extent of the non-zero data in K, PAt
        self._map_ok = np.ones(Nm, dtype=bool)  # W = {} needs no map
        self._w_bad = np.zeros(Nm, dtype=bool)  # W's KKT matrix singular: go straight to DAQP
        self._last_infeasible = np.zeros(Nm, dtype=bool)

        # Infeasibility certificates.
        self._ebox = self._tube_halfwidths()
        vabs = np.maximum(np.abs(np.asarray(qp.v_lo, float)), np.abs(np.asarray(qp.v_hi, float))).reshape(m)
        self._vmax = np.tile(vabs, Nm)
        self._p = c.p
        self._cert_ok = np.zeros(Nm, dtype=bool)
        # certificate as weights on the features phi = [1, tb (p), r_N (n), |x| + ebox (n)]
        self._cert_w = np.zeros((Nm, 1 + c.p + 2 * n))
        self._phi = np.ones((Nm, 1 + c.p + 2 * n))
        self._cert_data: dict[int, list] = {}

        self._kern = None
        self._kdata = self._kstate = None
        if self.settings.backend == "numba":
            self._init_kernel()
        elif self.settings.backend != "daqp":
            raise ValueError(f"settings.backend: expected 'numba' or 'daqp', got {self.settings.backend!r}")
        # DAQP workspaces: all built up front for the DAQP backend, on first use as the kernel's fallback
        self._daqp: list[_DaqpHorizon | None] = [
            None if self._kern is not None else self._setup_daqp(N) for N in range(1, Nm + 1)
        ]
        self._hcache: dict[tuple, tuple] = {}
        self._counts: Counter = Counter()
        self.times: dict[str, float] = {}
        self.reset_stats()

    @property
    def backend(self) -> str:
        """The backend in use ("numba" or "daqp"; "daqp" also when numba was requested but unavailable)."""
        return "daqp" if self._kern is None else "numba"

    @property
    def counts(self) -> Counter:
        """How horizons were settled since the last :meth:`reset_stats` (a fresh Counter).

        DAQP backend: "certificate" (stored Farkas certificate), "verified" (stored active set passed the
        KKT check), "daqp", "daqp-infeasible", "daqp-cold", "solver-error". Numba backend: "verified"
        (last active set passed the KKT check without dual iterations), "dual-active-set" (KKT point after
        Goldfarb-Idnani iterations), "certificate" (infeasibility proven by the dual ray's Farkas
        certificate), "kernel-cold-retry" and "kernel-fallback" (events, not settlements), and the DAQP
        counts of the horizons handed to DAQP.
        """
        out = Counter(self._counts)
        if self._kstate is not None:
            for name, v in zip(self._kmod.COUNT_NAMES, self._kstate.counts.tolist()):
                if v:
                    out[name] += v
        return out

    # ------------------------------------------------------------------ offline helpers
    def _init_kernel(self) -> None:
        """Import the numba kernels lazily and build their offline data (no compilation happens here)."""
        try:
            kernels = importlib.import_module("rvhmpc.mpc.kernels")
        except ImportError as exc:  # numba missing or broken
            logger.warning("axis %s: numba backend unavailable (%s); using the DAQP backend", self.qp.name, exc)
            return
        qp = self.qp
        self._kmod = kernels
        self._kdata = kernels.build_kernel_data(
            self.cond, qp.A, qp.B, self._EH, self._Eh, qp.Q, qp.R, self._ebox, self._vmax
        )
        self._kstate = kernels.new_state(self._kdata)
        self._kargs = self._kdata.args() + self._kstate.args()
        self._kern = kernels.solve_axis

    def _dq(self, h: int) -> _DaqpHorizon:
        """DAQP workspace of horizon index h (built on first use)."""
        dq = self._daqp[h]
        if dq is None:
            dq = self._daqp[h] = self._setup_daqp(h + 1)
        return dq

    def _tube_halfwidths(self) -> NDArray[np.float64]:
        """max |e_i| over E = {E_H e <= E_h}, per component (by 2n LPs); inf if E is unbounded."""
        n = self._n
        out = np.zeros(n)
        for i in range(n):
            for sgn in (1.0, -1.0):
                cvec = np.zeros(n)
                cvec[i] = -sgn
                res = linprog(cvec, A_ub=self._EH, b_ub=self._Eh, bounds=[(None, None)] * n, method="highs")
                if res.status == 0:
                    out[i] = max(out[i], abs(res.x[i]))
                else:
                    out[i] = np.inf
        if not np.all(np.isfinite(out)):
            logger.warning(
                "axis %s: tube E is unbounded or empty; infeasibility certificates disabled", self.qp.name
            )
        return out

    def _setup_daqp(self, N: int) -> _DaqpHorizon:
        """Condensed QP of horizon N in DAQP form (simple bounds on y, tube/box/terminal rows)."""
        c, n, m = self.cond, self._n, self._m
        d = n + N * m
        lo_c, hi_c = c.lo_common, c.hi_common
        rows, bl, bu, to_vals = [], [], [], []
        # simple bounds: z_0 (value indices 0..n-1) and v_0..v_{N-1} (voff..)
        simple_idx = np.r_[np.arange(n), c.voff + np.arange(N * m)]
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
        eq_pos = np.arange(eq_start, eq_start + n)
        sense[eq_pos] = 5
        model = daqp.Model()
        Hn = np.array(c.H[N - 1, :d, :d], order="C")  # DAQP needs writable buffers
        flag, _ = model.setup(Hn, np.zeros(d), A, bu_all, bl_all, sense)
        if flag < 0:
            raise RuntimeError(f"axis {self.qp.name!r}, N={N}: DAQP setup failed with exit flag {flag}")
        model.settings = {
            "primal_tol": self.settings.daqp_primal_tol,
            "eps_prox": 0.0,
            "iter_limit": self.settings.daqp_iter_limit,
        }
        return _DaqpHorizon(
            model=model, bu=bu_all, bl=bl_all, sense=sense,
            tube_sl=slice(d, d + c.p), eq_sl=slice(eq_start, eq_start + n),
            to_vals=np.r_[np.arange(n), c.voff + np.arange(N * m), np.array(to_vals)].astype(np.intp),
            n_ineq=int(eq_start),
        )

    def nbytes(self) -> int:
        """Bytes of offline data and warm-start buffers held in numpy arrays (DAQP workspaces excluded)."""
        own = sum(
            a.nbytes
            for a in (self._lo, self._hi, self._bnd2, self._zmask, self._umask, self._w_idx, self._w_side,
                      self._w_bidx, self._K, self._PAt, self._cert_w, self._phi)
        )
        built = [(N, h) for N, h in enumerate(self._daqp, start=1) if h is not None]
        dq = sum(h.bu.nbytes + h.bl.nbytes + h.sense.nbytes + h.to_vals.nbytes for _, h in built)
        dq += sum(8 * self.cond.d(N) ** 2 for N, _ in built)  # DAQP's copies of H_N
        if self._kdata is not None:
            c = self.cond
            dq += self._kdata.nbytes(shared=(c.G, c.P, c.Mv)) + self._kstate.nbytes()
        return int(self.cond.nbytes() + own + dq)

    def reset_stats(self) -> None:
        """Zero :attr:`counts` and :attr:`times`."""
        self._counts.clear()
        if self._kstate is not None:
            self._kstate.counts[:] = 0
            self._kstate.iters[:] = 0
        stages = ("prep", "kernel", "daqp", "certgen", "output") if self._kern is not None else (
            "prep", "certificate", "build", "verify", "daqp", "certgen", "output")
        self.times = dict.fromkeys(stages, 0.0)

    def reset_warm_start(self) -> None:
        """Forget active sets, certificates and DAQP working sets (results do not change)."""
        self._w_cnt[:] = 0
        self._w_idx[:] = self._dummy
        self._w_side[:] = 1.0
        self._w_bidx[:] = self._dummy
        self._map_ok[:] = True
        self._w_bad[:] = False
        self._last_infeasible[:] = False
        self._K[:] = 0.0
        self._PAt[:] = 0.0
        self._ext[:] = 0
        self._cert_ok[:] = False
        for h in self._daqp:
            if h is not None:
                h.model.update(sense=h.sense)
        if self._kstate is not None:
            self._kstate.reset(self._kdata)

    # ------------------------------------------------------------------ online
    def _select(self, horizons: Sequence[int]) -> tuple[NDArray[np.intp], slice | NDArray[np.intp]]:
        key = tuple(horizons)
        hit = self._hcache.get(key)
        if hit is not None:
            return hit
        hs = np.array([int(N) for N in key], dtype=np.intp)
        if hs.size == 0:
            out = (hs, hs)
        else:
            if hs.min() < 1 or hs.max() > self._Nm:
                raise ValueError(f"horizons: each must be in [1, N_max={self._Nm}], got {list(key)}")
            hs = hs - 1
            contiguous = bool(np.all(np.diff(hs) == 1))
            out = (hs, slice(int(hs[0]), int(hs[-1]) + 1) if contiguous else hs)
        if len(self._hcache) >= _HORIZON_CACHE_SIZE:
            self._hcache.clear()
        self._hcache[key] = out
        return out

    def solve(
        self, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int]
    ) -> list[HorizonSolution]:
        """Solve the per-horizon problem for every N in ``horizons``.

        Parameters
        ----------
        x : (n,) ndarray
            Measured state x(k).
        r : (>= N_max + 1, n) ndarray
            Reference; row j is r(k + j).
        horizons : sequence of int
            Candidate horizons in [1, N_max], returned in this order.

        Returns
        -------
        list of HorizonSolution
            ``cost`` excludes gamma N; ``solve_time`` is the horizon's share of the batched work plus its
            own DAQP time.

        Raises
        ------
        ValueError
            If shapes are wrong, an input is not finite or a horizon is out of range.
        """
        t0 = perf_counter()
        tm = self.times
        hs, sel = self._select(horizons)
        Hn = hs.size
        if Hn == 0:
            return []
        n, Nm = self._n, self._Nm
        x = np.asarray(x, dtype=float)
        r = np.asarray(r, dtype=float)
        if x.shape != (n,):
            raise ValueError(f"x: expected shape ({n},), got {x.shape}")
        if r.ndim != 2 or r.shape[1] != n or r.shape[0] < Nm + 1:
            raise ValueError(f"r: expected shape ({Nm + 1}, {n}) (row j is r(k + j)), got {r.shape}")
        rr = r[: Nm + 1]
        rf = rr.reshape(-1)
        if not rf.flags.c_contiguous:
            rf = np.ascontiguousarray(rf)
        if not math.isfinite(float(x.sum()) + float(rf.sum())):
            raise ValueError("x, r: inputs must be finite")

        if self._kern is not None:
            return self._solve_kernel(hs, x, rr, rf, t0)
        tb = self._EH @ x - self._Eh
        status = np.zeros(Hn, dtype=np.int8)
        Y = np.empty((Hn, self._D))
        t1 = perf_counter()
        tm["prep"] += t1 - t0

        # 1. stored infeasibility certificates
        npend = Hn
        if self.settings.certificates:
            cok = self._cert_ok[sel]
            if cok.any():
                margin, scale = self._cert_margin(sel, hs, x, tb, rr)
                proven = cok & (margin < -TOL_CERT * (1.0 + scale))
                status[proven] = _ST_INFEASIBLE
                nproven = int(np.count_nonzero(proven))
                self._counts["certificate"] += nproven
                npend -= nproven
            t2 = perf_counter()
            tm["certificate"] += t2 - t1
            t1 = t2

        # 2. batched guess-and-verify (worth its fixed numpy cost only for many horizons)
        batched = npend > self.settings.direct_max
        if batched:
            self._batched(hs, sel, rf, tb, status, Y)
            t1 = perf_counter()

        # 3. DAQP for whatever is left
        own_time = None
        left = np.flatnonzero(status == _ST_PENDING)
        if left.size:
            own_time = [0.0] * Hn
            for i in left.tolist():
                ta = perf_counter()
                status[i] = self._solve_daqp(int(hs[i]), rf, tb, rr, x, Y, i, batched)
                own_time[i] = perf_counter() - ta
            tm["daqp"] += sum(own_time)
            t1 = perf_counter()
        infeas = status == _ST_INFEASIBLE
        self._last_infeasible[hs] = infeas

        out = self._outputs(hs, sel, rf, Y, status, t0, own_time)
        tm["output"] += perf_counter() - t1
        return out

    def _solve_kernel(self, hs, x, rr, rf, t0) -> list[HorizonSolution]:
        """Numba backend: one kernel call for all horizons, DAQP for any horizon the kernel hands back."""
        tm = self.times
        t1 = perf_counter()
        tm["prep"] += t1 - t0
        if not self.settings.certificates:
            self._kstate.cok[:] = False
        status, cost, Y, Z, U = self._kern(hs, x, rf, *self._kargs)
        t2 = perf_counter()
        tm["kernel"] += t2 - t1
        own_time = None
        if status.min() == _ST_PENDING:  # rare: DAQP settles what the kernel could not
            tb = self._EH @ x - self._Eh
            own_time = [0.0] * hs.size
            kd = self._kdata
            for i in np.flatnonzero(status == _ST_PENDING).tolist():
                ta = perf_counter()
                h = int(hs[i])
                st = self._solve_daqp(h, rf, tb, rr, x, Y, i, False)
                if st <= _ST_DAQP:
                    cost[i] = self._kmod.plan_from_y(Y[i], h + 1, kd.A, kd.B, rf, kd.Q, kd.R, Z, U, i)
                    if not math.isfinite(cost[i]):
                        st = _ST_ERROR
                        self._counts["solver-error"] += 1
                status[i] = st
                own_time[i] = perf_counter() - ta
            tm["daqp"] += sum(own_time)
            t2 = perf_counter()
        Hn = hs.size
        total = t2 - t0
        if own_time is None:
            share = [total / Hn] * Hn
        else:
            base = (total - sum(own_time)) / Hn
            share = [base + t for t in own_time]
        out = []
        HS = HorizonSolution
        for i, (N, s, J) in enumerate(zip((hs + 1).tolist(), status.tolist(), cost.tolist())):
            if s <= _ST_DAQP:
                out.append(HS(N, True, J, Z[i, : N + 1], U[i, :N], _STATUS_TEXT[s], share[i]))
            else:
                out.append(HS(N, False, math.inf, None, None, _STATUS_TEXT[s], share[i]))
        tm["output"] += perf_counter() - t2
        return out

    def _batched(self, hs, sel, rf, tb, status, Y) -> None:
        """Step 2 of the algorithm for the pending horizons; fills ``Y`` and ``status`` of the verified."""
        tm = self.times
        t1 = perf_counter()
        toff, dummy = self._toff, self._dummy
        self._lo[:, toff:dummy] = tb
        self._bnd2[toff:dummy] = tb
        pend = status == _ST_PENDING
        if pend.all():
            G = self._G[sel]
            pos, hsub, hidx = None, sel, hs
        else:
            pos = np.flatnonzero(pend)
            hidx = hs[pos]
            hsub = hidx
            G = self._G[hidx]
        Y0p = (G.reshape(-1, G.shape[2]) @ rf).reshape(-1, self._D)
        V0p = Y0p @ self._MvT
        need = ~self._map_ok[hsub]
        if need.any():
            self._build(hidx[need])
        t2 = perf_counter()
        tm["build"] += t2 - t1
        t1 = t2
        Yv, ok = self._verify(hsub, Y0p, V0p)
        nok = int(np.count_nonzero(ok))
        if nok:
            good = np.flatnonzero(ok) if pos is None else pos[ok]
            Y[good] = Yv[ok]
            status[good] = np.where(self._w_cnt[hidx[ok]] == 0, _ST_UNCONSTRAINED, _ST_VERIFIED)
            self._counts["verified"] += nok
        tm["verify"] += perf_counter() - t1

    def _cert_margin(self, sel, hs, x, tb, rr) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Farkas margin of the stored certificates at (x, r); negative proves infeasibility.

        margin = c0 - lt . tb + nu . r_N + rz . (|x| + ebox) + rv, with tb = E_H x - E_h; the last two terms
        bound |rho' y| over the feasible set (rho is the certificate's stationarity residual).
        """
        ph = self._phi[: hs.size]
        p, n = self._p, self._n
        ph[:, 1 : 1 + p] = tb
        ph[:, 1 + p : 1 + p + n] = rr[hs + 1]
        ph[:, 1 + p + n :] = np.abs(x) + self._ebox
        w = self._cert_w[sel]
        margin = np.einsum("hf,hf->h", w, ph)
        scale = np.einsum("hf,hf->h", np.abs(w), np.abs(ph))
        return margin, scale

    def _rows(self, k: int) -> NDArray[np.intp]:
        """(k, 1) row offsets into a flattened (k, L1) array."""
        ro = self._rowoff.get(k)
        if ro is None:
            ro = (np.arange(k, dtype=np.intp) * self._L1)[:, None]
            self._rowoff[k] = ro
        return ro

    def _build(self, hb: NDArray[np.intp]) -> None:
        """Invert S = A_W P A_W' and store K = S^{-1}, P A_W' for the horizons ``hb`` (batched).

        Invariant: K[h] and PAt[h] are zero outside their leading ``ext[h]`` rows/columns, and rows/columns
        between a horizon's own |W| and ``ext[h]`` of K are an identity block (padding, multiplier 0).
        """
        cnt = self._w_cnt[hb]
        wm = int(cnt.max())
        self._w_bad[hb] = False
        self._map_ok[hb] = True
        if wm == 0:
            return
        k = hb.size
        Aw = self._Mv[self._w_idx[hb, :wm]]  # (k, wm, D); padding rows index the zero dummy row
        PAt = np.matmul(self._P[hb], Aw.transpose(0, 2, 1))
        S = np.matmul(Aw, PAt)
        S.reshape(k, -1)[:, :: wm + 1] += self._ar[:wm] >= cnt[:, None]
        try:
            K = np.linalg.inv(S)
        except np.linalg.LinAlgError:
            K = np.zeros_like(S)
            for i in range(k):
                try:
                    K[i] = np.linalg.inv(S[i])
                except np.linalg.LinAlgError:
                    self._w_bad[hb[i]] = True
        old = int(self._ext[hb].max())
        if old > wm:
            self._K[hb, wm:old, :old] = 0.0
            self._K[hb, :wm, wm:old] = 0.0
            self._PAt[hb, :, wm:old] = 0.0
        self._K[hb, :wm, :wm] = K
        self._PAt[hb, :, :wm] = PAt
        self._ext[hb] = wm

    def _verify(self, hsub, Y0, V0) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """KKT point (k, D) of each horizon's stored active set and whether it is the QP optimum (k,)."""
        cnt = self._w_cnt[hsub]
        wm = int(cnt.max())
        lo, hi = self._lo[hsub], self._hi[hsub]
        if wm == 0:
            return Y0, np.maximum(lo - V0, V0 - hi).max(1) <= TOL_PRIMAL
        k = V0.shape[0]
        flat = self._w_idx[hsub, :wm] + self._rows(k)
        bnd = self._bnd2[self._w_bidx[hsub, :wm]]
        e = V0.ravel()[flat] - bnd
        mu = np.matmul(self._K[hsub, :wm, :wm], e[:, :, None])[:, :, 0]
        Y = Y0 - np.matmul(self._PAt[hsub, :, :wm], mu[:, :, None])[:, :, 0]
        V = Y @ self._MvT
        viol = np.maximum(np.maximum(lo - V, V - hi).max(1), np.abs(V.ravel()[flat] - bnd).max(1))
        smu = self._w_side[hsub, :wm] * mu
        ok = (viol <= TOL_PRIMAL) & (smu.min(1) >= -TOL_DUAL * (1.0 + np.abs(mu).max(1)))
        if self._w_bad.any():
            ok &= ~self._w_bad[hsub]
        return Y, ok

    def _set_active_set(self, h: int, lam: NDArray[np.float64], dq: _DaqpHorizon) -> None:
        """Store DAQP's optimal active set as the warm start of horizon index ``h``."""
        act = np.flatnonzero(lam[: dq.n_ineq])
        c = act.size
        if c > self._cap[h]:
            act, c = act[:0], 0
        vi = dq.to_vals[act]
        sd = np.sign(lam[act])
        self._w_cnt[h] = c
        self._w_idx[h, :c] = vi
        self._w_idx[h, c:] = self._dummy
        self._w_side[h, :c] = sd
        self._w_side[h, c:] = 1.0
        self._w_bidx[h] = self._w_idx[h] + self._L1 * (self._w_side[h] > 0)
        self._map_ok[h] = c == 0

    def _solve_daqp(self, h, rf, tb, rr, x, Y, i, record: bool) -> int:
        """DAQP on horizon index ``h``; writes Y[i] and returns the status code.

        ``record``: store DAQP's active set as the horizon's warm start for the batched check.
        """
        N = h + 1
        d = self._n + N * self._m
        dq = self._dq(h)
        dq.bl[dq.tube_sl] = tb
        dq.bu[dq.eq_sl] = rr[N]
        dq.bl[dq.eq_sl] = rr[N]
        nrN = (N + 1) * self._n
        f = self._PhiQm2[:d, :nrN] @ rf[:nrN]  # f_N = -2 sum_{j<=N} Phi_j' Q r_j
        dq.model.update(f=f, bupper=dq.bu, blower=dq.bl)
        y, _, flag, info = dq.model.solve()
        if flag != DAQP_OPTIMAL and flag != DAQP_INFEASIBLE:
            logger.debug("axis %s N=%d: DAQP exit flag %d, retrying cold", self.qp.name, N, flag)
            self._counts["daqp-cold"] += 1
            dq.model.update(sense=dq.sense)
            y, _, flag, info = dq.model.solve()
        if flag == DAQP_OPTIMAL and math.isfinite(float(y.sum())):
            Y[i, :d] = y
            Y[i, d:] = 0.0
            lam = info["lam"]
            if record:
                self._set_active_set(h, lam, dq)
            self._counts["daqp"] += 1
            return _ST_DAQP if lam[: dq.n_ineq].any() else _ST_UNCONSTRAINED
        if flag == DAQP_INFEASIBLE:
            self._counts["daqp-infeasible"] += 1
            dq.model.update(sense=dq.sense)  # a stale working set is a poor start for the next solve
            if self.settings.certificates and self._last_infeasible[h]:
                ta = perf_counter()
                self._make_certificate(h, x, tb, rr)
                self.times["certgen"] += perf_counter() - ta
            return _ST_INFEASIBLE
        logger.warning("axis %s N=%d: DAQP failed with exit flag %d (cold retry too)", self.qp.name, N, flag)
        self._counts["solver-error"] += 1
        dq.model.update(sense=dq.sense)
        return _ST_ERROR

    # ------------------------------------------------------------------ certificates
    def _cert_model(self, h: int) -> list:
        """Farkas QP of horizon index h: static rows and a persistent DAQP workspace (built on first use).

        Variables (lambda, nu): lambda >= 0 weights the one-sided rows g_k' y <= c_k (upper bounds, negated
        lower bounds, negated tube rows), nu the terminal rows C y = r_N. Constraints: the d_N rows of
        sum_k lambda_k g_k + C' nu = 0 (equalities) and one row c' lambda + r_N' nu <= -1.
        """
        got = self._cert_data.get(h)
        if got is not None:
            return got
        c, n, m = self.cond, self._n, self._m
        N = h + 1
        d = n + N * m
        lo, hi = c.lo[h], c.hi[h]
        tube = np.zeros(c.L1, dtype=bool)
        tube[c.toff : c.dummy] = True
        up = np.flatnonzero(np.isfinite(hi) & ~tube)
        dn = np.flatnonzero(np.isfinite(lo) & ~tube)
        Gt = np.concatenate([c.Mv[up, :d].T, -c.Mv[dn, :d].T, -c.Mv[tube, :d].T, c.Phi[N][:, :d].T], axis=1)
        nv = Gt.shape[1]
        nl = nv - n
        cstat = np.concatenate([c.hi_common[up], -c.lo_common[dn]])
        A = np.ascontiguousarray(np.vstack([Gt, np.zeros((1, nv))]))
        bu = np.concatenate([np.full(nv, np.inf), np.zeros(d), [-1.0]])
        bl = np.concatenate([np.zeros(nl), np.full(n, -np.inf), np.zeros(d), [-np.inf]])
        sense = np.zeros(bu.size, dtype=np.int32)
        sense[nv : nv + d] = 5
        got = [up.size, dn.size, np.ascontiguousarray(Gt), cstat, A, bu, bl, sense, None]
        self._cert_data[h] = got
        return got

    def _make_certificate(self, h: int, x, tb, rr) -> None:
        """Minimum-norm Farkas certificate of horizon index h at (x, r), by DAQP; stored if it proves.

        Solves  min 1/2 ||(lambda, nu)||^2  s.t.  sum_k lambda_k g_k + C' nu = 0,  c' lambda + r_N' nu <= -1,
        lambda >= 0, which is feasible iff the horizon's QP is infeasible. The workspace is kept, so a later
        certificate of the same horizon starts from this one's working set.
        """
        self._cert_ok[h] = False
        if not np.all(np.isfinite(self._ebox)):
            return
        n = self._n
        N = h + 1
        cm = self._cert_model(h)
        nu_, nd, Gt, cstat, A, bu, bl, sense, model = cm
        nv = Gt.shape[1]
        nl = nv - n
        A[-1, : nu_ + nd] = cstat
        A[-1, nu_ + nd : nl] = -tb
        A[-1, nl:] = rr[N]
        if model is None:
            model = daqp.Model()
            flag, _ = model.setup(np.eye(nv), np.zeros(nv), A, bu, bl, sense)
            model.settings = {"primal_tol": 1e-12, "eps_prox": 0.0, "iter_limit": 20 * nv}
            cm[8] = model
        else:
            model.update(A=A)
        sol, _, flag, _ = model.solve()
        if flag != DAQP_OPTIMAL or not math.isfinite(float(sol.sum())):
            logger.debug("axis %s N=%d: no Farkas certificate (DAQP flag %d)", self.qp.name, N, flag)
            model.update(sense=sense)
            return
        lam = np.maximum(sol[:nl], 0.0)
        sol[:nl] = lam
        nu = sol[nl:]
        rho = Gt @ sol
        rv = np.abs(rho[n:])
        nz = rv > 0.0
        rv = float(rv[nz] @ self._vmax[: rv.size][nz]) if nz.any() else 0.0
        w = self._cert_w[h]
        w[0] = float(cstat @ lam[: nu_ + nd]) + rv
        w[1 : 1 + self._p] = -lam[nu_ + nd :]
        w[1 + self._p : 1 + self._p + n] = nu
        w[1 + self._p + n :] = np.abs(rho[:n])
        margin, scale = self._cert_margin(slice(h, h + 1), np.array([h]), x, tb, rr)
        self._cert_ok[h] = bool(margin[0] < -TOL_CERT * (1.0 + scale[0]))

    # ------------------------------------------------------------------ outputs
    def _outputs(self, hs, sel, rf, Y, status, t0, own_time) -> list[HorizonSolution]:
        n, m, Nm = self._n, self._m, self._Nm
        Hn = hs.size
        feas = status <= _ST_DAQP
        if not feas.all():
            Y[~feas] = 0.0
        V = Y @ self._MvT
        Zf = V[:, : self._nr]
        dz = ((Zf - rf).reshape(-1, n) @ self._Lq).reshape(Hn, -1)
        U = Y[:, n:]
        du = (U.reshape(-1, m) @ self._Lr).reshape(Hn, -1)
        J = np.einsum("hj,hj->h", dz * dz, self._zmask[sel])
        J += np.einsum("hj,hj->h", du * du, self._umask[sel])
        bad = None if math.isfinite(float(J[feas].sum())) else feas & ~np.isfinite(J)
        if bad is not None:
            logger.warning("axis %s: non-finite plan for horizons %s", self.qp.name, (hs[bad] + 1).tolist())
            status[bad] = _ST_ERROR
            self._counts["solver-error"] += int(bad.sum())
        Z = Zf.reshape(Hn, Nm + 1, n)
        U = U.reshape(Hn, Nm, m)
        total = perf_counter() - t0
        if own_time is None:
            share = [total / Hn] * Hn
        else:
            base = (total - sum(own_time)) / Hn
            share = [base + t for t in own_time]
        out = []
        J_list = J.tolist()
        for i, (N, s) in enumerate(zip((hs + 1).tolist(), status.tolist())):
            if s <= _ST_DAQP:
                out.append(
                    HorizonSolution(N, True, J_list[i], Z[i, : N + 1], U[i, :N], _STATUS_TEXT[s], share[i])
                )
            else:
                out.append(HorizonSolution(N, False, math.inf, None, None, _STATUS_TEXT[s], share[i]))
        return out
