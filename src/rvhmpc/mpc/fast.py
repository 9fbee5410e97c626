"""Fast exact per-horizon solver: batched active-set verification over all horizons, DAQP for the rest.

Implements :class:`rvhmpc.mpc.types.HorizonSolver` for the condensed problem of
:mod:`rvhmpc.mpc.condensed` (eq. 6-7 with the dynamics eliminated). Every returned plan is the exact
optimum of the convex QP, certified by its KKT conditions or by DAQP; nothing is approximated.

Algorithm (one call, candidate horizons N in ``horizons``, all stacked along a leading axis):

1. **Equality-constrained optimum.** y0_N = G_N r_flat, one matrix product for all horizons
   (G_N is the offline solution of the KKT system [H_N, C_N'; C_N, 0], see ``condense``).
2. **Infeasibility certificates.** A horizon found infeasible earlier keeps a Farkas certificate
   (lambda >= 0, nu) with lambda' G + nu' C = rho ~ 0. It proves the horizon infeasible again iff
   lambda' c(x, r) + nu' r_N + |rho|' ybound(x) < 0, a dot product per horizon (``_cert_margin``).
   Only proofs are used: a certificate that no longer proves anything sends the horizon on to step 3.
3. **Guess and verify (batched).** Each horizon keeps its last optimal active set W (warm start). The
   KKT point of the equality-constrained problem with W held active is y = y0 - P A_W' mu,
   mu = (A_W P A_W')^{-1} (A_W y0 - b_W); it is the exact QP optimum iff it is primal feasible, the rows
   of W are at their bounds and every multiplier has the right sign (tolerances ``TOL_PRIMAL``,
   ``TOL_DUAL``). W = {} gives the "unconstrained-optimal" plans. Horizons that fail are updated by
   the primal-dual active-set rule (keep rows with correctly signed multipliers, add violated rows) and
   re-verified, at most ``PDAS_ROUNDS`` times, all batched.
4. **DAQP.** Remaining horizons go to DAQP, one persistent ``daqp.Model`` per horizon: only f and the
   x/r-dependent bounds are updated, so DAQP restarts from its own last working set. Its infeasible exit
   flag (-1) is the verdict; then a Farkas certificate is computed (a small DAQP QP on the dual, see
   ``_make_certificate``) for step 2 of later calls. Any other non-optimal flag triggers one cold solve
   and then status "solver-error" (feasible=False). DAQP's active set becomes the horizon's warm start.

Costs are evaluated directly from the plan (sum ||z_j - r_j||_Q^2 + ||v_j||_R^2), not from the QP value,
so they carry no cancellation error.
"""

from __future__ import annotations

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

from rvhmpc.mpc.condensed import CondensedAxis, condense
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
    pdas_rounds : int
        Batched primal-dual active-set updates tried before a horizon goes to DAQP.
    certificates : bool
        Keep and re-check Farkas certificates of infeasible horizons.
    daqp_primal_tol : float
        DAQP ``primal_tol`` (its default 1e-6 is too loose for 1e-9 agreement).
    daqp_iter_limit : int
        DAQP ``iter_limit``.
    """

    pdas_rounds: int = 2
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
    tube_pos: NDArray[np.intp]
    eq_pos: NDArray[np.intp]
    to_vals: NDArray[np.intp]  # DAQP constraint index -> value-vector index (-1 for equality rows)


class FastSolver:
    """Exact per-horizon solver of one axis (see the module docstring for the algorithm).

    Parameters
    ----------
    qp : AxisQP
    settings : FastSolverSettings, optional

    Attributes
    ----------
    qp : AxisQP
    cond : CondensedAxis
        Offline condensed data.
    counts : collections.Counter
        How horizons were settled since the last :meth:`reset_stats` ("certificate", "verified-0",
        "verified-pdas", "daqp", "daqp-infeasible", "solver-error", "daqp-cold").
    times : dict[str, float]
        Cumulative wall time [s] per stage ("prep", "certificate", "verify", "pdas", "build", "daqp",
        "certgen", "output") since the last :meth:`reset_stats`.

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
        self._Q = np.asarray(qp.Q, dtype=float)
        self._R = np.asarray(qp.R, dtype=float)
        self._G2 = c.G  # (Nm, D, nr)
        self._MvT = c.MvT
        self._lo = np.array(c.lo)  # writable copies: tube entries set per call
        self._hi = np.array(c.hi)
        self._bnd2 = np.concatenate([c.lo_common, c.hi_common])  # lower | upper bound of each row
        self._smask = (np.arange(Nm + 1)[None, :] <= np.arange(1, Nm + 1)[:, None]).astype(float)
        self._vmask = (np.arange(Nm)[None, :] < np.arange(1, Nm + 1)[:, None]).astype(float)
        self._cap = np.arange(1, Nm + 1) * m  # LICQ bound on |W| (d_N minus n equality rows)

        # Warm-start state per horizon (index N - 1).
        self._Wc = Wc = Nm * m
        self._w_cnt = np.zeros(Nm, dtype=np.intp)
        self._w_idx = np.full((Nm, Wc), c.dummy, dtype=np.intp)
        self._w_side = np.ones((Nm, Wc))
        self._w_bidx = np.full((Nm, Wc), c.dummy, dtype=np.intp)
        self._K = np.zeros((Nm, Wc, Wc))
        self._PAt = np.zeros((Nm, D, Wc))
        self._map_ok = np.ones(Nm, dtype=bool)  # W = {} needs no map
        self._w_bad = np.zeros(Nm, dtype=bool)  # W's KKT matrix singular: go straight to DAQP

        # Infeasibility certificates.
        self._ebox = self._tube_halfwidths()
        vabs = np.maximum(np.abs(np.asarray(qp.v_lo, float)), np.abs(np.asarray(qp.v_hi, float))).reshape(m)
        self._vmax = np.tile(vabs, Nm)
        self._cert_ok = np.zeros(Nm, dtype=bool)
        self._cert_c0 = np.zeros(Nm)
        self._cert_lt = np.zeros((Nm, c.p))
        self._cert_nu = np.zeros((Nm, n))
        self._cert_rz = np.zeros((Nm, n))
        self._cert_rv = np.zeros(Nm)
        self._cert_data: dict[int, tuple] = {}

        self._daqp = [self._setup_daqp(N) for N in range(1, Nm + 1)]
        self._hcache: dict[tuple, tuple] = {}
        self.counts: Counter = Counter()
        self.times: dict[str, float] = {}
        self.reset_stats()

    # ------------------------------------------------------------------ offline helpers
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
            logger.warning("axis %s: tube E is unbounded or empty; infeasibility certificates disabled", self.qp.name)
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
        tube_pos = np.arange(d, d + c.p)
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
            model=model, bu=bu_all, bl=bl_all, sense=sense, tube_pos=tube_pos, eq_pos=eq_pos,
            to_vals=np.r_[np.arange(n), c.voff + np.arange(N * m), np.array(to_vals)].astype(np.intp),
        )

    def nbytes(self) -> int:
        """Bytes of offline data and warm-start buffers held in numpy arrays (DAQP workspaces excluded)."""
        own = sum(
            a.nbytes
            for a in (self._lo, self._hi, self._bnd2, self._smask, self._vmask, self._w_idx, self._w_side,
                      self._w_bidx, self._K, self._PAt, self._cert_lt, self._cert_nu, self._cert_rz)
        )
        dq = sum(h.bu.nbytes + h.bl.nbytes + h.sense.nbytes + h.to_vals.nbytes for h in self._daqp)
        dq += sum(self.cond.H[N - 1, : self.cond.d(N), : self.cond.d(N)].nbytes for N in range(1, self._Nm + 1))
        return int(self.cond.nbytes() + own + dq)

    def reset_stats(self) -> None:
        """Zero :attr:`counts` and :attr:`times`."""
        self.counts.clear()
        self.times = dict.fromkeys(
            ("prep", "certificate", "verify", "pdas", "build", "daqp", "certgen", "output"), 0.0
        )

    def reset_warm_start(self) -> None:
        """Forget active sets, certificates and DAQP working sets (results do not change)."""
        self._w_cnt[:] = 0
        self._w_idx[:] = self._dummy
        self._w_side[:] = 1.0
        self._w_bidx[:] = self._dummy
        self._map_ok[:] = True
        self._w_bad[:] = False
        self._cert_ok[:] = False
        for h in self._daqp:
            h.model.update(sense=h.sense)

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
        n, m, Nm = self._n, self._m, self._Nm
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

        tb = self._EH @ x - self._Eh
        toff, dummy = self._toff, self._dummy
        self._lo[:, toff:dummy] = tb
        self._bnd2[toff:dummy] = tb
        G = self._G2[sel]
        Y0 = (G.reshape(-1, G.shape[2]) @ rf).reshape(Hn, self._D)
        V0 = Y0 @ self._MvT
        status = np.zeros(Hn, dtype=np.int8)
        Y = np.empty_like(Y0)
        t1 = perf_counter()
        tm["prep"] += t1 - t0

        # 2. certificates
        if self.settings.certificates:
            cok = self._cert_ok[sel]
            if cok.any():
                margin, scale = self._cert_margin(sel, hs, x, tb, rr)
                proven = cok & (margin < -TOL_CERT * (1.0 + scale))
                status[proven] = _ST_INFEASIBLE
                self.counts["certificate"] += int(proven.sum())
            t2 = perf_counter()
            tm["certificate"] += t2 - t1
            t1 = t2

        # 3. guess and verify, batched
        pend = status == _ST_PENDING
        if pend.all():
            pos, hsub = None, sel
            Y0p, V0p = Y0, V0
        else:
            pos = np.flatnonzero(pend)
            hsub = hs[pos]
            Y0p, V0p = Y0[pos], V0[pos]
        hidx = hs if pos is None else hsub
        if pos is None or pos.size:
            need = ~self._map_ok[hsub]
            if need.any():
                self._build(hidx[need])
                t2 = perf_counter()
                tm["build"] += t2 - t1
                t1 = t2
            Yv, Vv, mu, ok, wm = self._verify(hsub, Y0p, V0p)
            ok &= ~self._w_bad[hsub]
            cnt = self._w_cnt[hsub]
            st = np.where(cnt == 0, _ST_UNCONSTRAINED, _ST_VERIFIED).astype(np.int8)
            if pos is None:
                Y[ok] = Yv[ok]
                status[ok] = st[ok]
                fail_pos = np.flatnonzero(~ok)
            else:
                Y[pos[ok]] = Yv[ok]
                status[pos[ok]] = st[ok]
                fail_pos = pos[~ok]
            self.counts["verified-0"] += int(ok.sum())
            t2 = perf_counter()
            tm["verify"] += t2 - t1
            t1 = t2

            # PDAS rounds on the failures
            rounds = self.settings.pdas_rounds
            if fail_pos.size and rounds > 0:
                keep = ~ok
                Yf0, Vf0 = Y0p[keep], V0p[keep]
                Vf, muf = Vv[keep], (mu[keep] if mu is not None else None)
                hf = hidx[keep]
                fp = fail_pos
                for _ in range(rounds):
                    go = self._pdas_update(hf, Vf, muf, wm)
                    if not go.any():
                        break
                    fp, hf, Yf0, Vf0 = fp[go], hf[go], Yf0[go], Vf0[go]
                    ta = perf_counter()
                    self._build(hf)
                    tm["build"] += perf_counter() - ta
                    Yv, Vf, muf, okf, wm = self._verify(hf, Yf0, Vf0)
                    okf &= ~self._w_bad[hf]
                    if okf.any():
                        cnt = self._w_cnt[hf[okf]]
                        Y[fp[okf]] = Yv[okf]
                        status[fp[okf]] = np.where(cnt == 0, _ST_UNCONSTRAINED, _ST_VERIFIED)
                        self.counts["verified-pdas"] += int(okf.sum())
                    nk = ~okf
                    if not nk.any():
                        break
                    fp, hf, Yf0, Vf0, Vf = fp[nk], hf[nk], Yf0[nk], Vf0[nk], Vf[nk]
                    muf = muf[nk] if muf is not None else None
                t2 = perf_counter()
                tm["pdas"] += t2 - t1
                t1 = t2

        # 4. DAQP for whatever is left
        own_time = None
        left = np.flatnonzero(status == _ST_PENDING)
        if left.size:
            own_time = np.zeros(Hn)
            F = self._linear_terms(rr)
            for i in left:
                ta = perf_counter()
                status[i] = self._solve_daqp(int(hs[i]), F, tb, rr, x, Y, i)
                own_time[i] = perf_counter() - ta
            tm["daqp"] += float(own_time.sum())
            t1 = perf_counter()

        # outputs
        out = self._outputs(hs, sel, rr, Y, status, t0, own_time)
        tm["output"] += perf_counter() - t1
        return out

    def _cert_margin(self, sel, hs, x, tb, rr) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Farkas margin of the stored certificates at (x, r); negative proves infeasibility."""
        rN = rr[hs + 1]
        lt, nu = self._cert_lt[sel], self._cert_nu[sel]
        t_lt = lt @ tb
        t_nu = np.einsum("hi,hi->h", nu, rN)
        yb = np.abs(x) + self._ebox
        c0 = self._cert_c0[sel]
        margin = c0 - t_lt + t_nu + self._cert_rz[sel] @ yb + self._cert_rv[sel]
        scale = np.abs(c0) + np.abs(lt) @ np.abs(tb) + np.einsum("hi,hi->h", np.abs(nu), np.abs(rN))
        return margin, scale

    def _build(self, hb: NDArray[np.intp]) -> None:
        """Factor A_W P A_W' and store K = inverse and P A_W' for the horizons ``hb`` (batched)."""
        cnt = self._w_cnt[hb]
        wm = int(cnt.max()) if cnt.size else 0
        self._w_bad[hb] = False
        if wm == 0:
            self._map_ok[hb] = True
            return
        k = hb.size
        Aw = self.cond.Mv[self._w_idx[hb, :wm]]  # (k, wm, D), padding rows are zero
        PAt = np.matmul(self.cond.P[hb], Aw.transpose(0, 2, 1))
        S = np.matmul(Aw, PAt)
        S.reshape(k, -1)[:, :: wm + 1] += np.arange(wm)[None, :] >= cnt[:, None]
        try:
            K = np.linalg.inv(S)
        except np.linalg.LinAlgError:
            K = np.zeros_like(S)
            for i in range(k):
                try:
                    K[i] = np.linalg.inv(S[i])
                except np.linalg.LinAlgError:
                    self._w_bad[hb[i]] = True
        self._K[hb] = 0.0
        self._K[hb, :wm, :wm] = K
        self._PAt[hb] = 0.0
        self._PAt[hb, :, :wm] = PAt
        self._map_ok[hb] = True

    def _verify(self, hsub, Y0, V0):
        """KKT point of each horizon's current active set and whether it is the QP optimum."""
        cnt = self._w_cnt[hsub]
        wm = int(cnt.max()) if cnt.size else 0
        lo, hi = self._lo[hsub], self._hi[hsub]
        if wm == 0:
            ok = np.maximum(lo - V0, V0 - hi).max(1) <= TOL_PRIMAL
            return Y0, V0, None, ok, 0
        idx = self._w_idx[hsub, :wm]
        bnd = self._bnd2[self._w_bidx[hsub, :wm]]
        e = np.take_along_axis(V0, idx, 1) - bnd
        mu = np.matmul(self._K[hsub, :wm, :wm], e[:, :, None])[:, :, 0]
        Y = Y0 - np.matmul(self._PAt[hsub, :, :wm], mu[:, :, None])[:, :, 0]
        V = Y @ self._MvT
        viol = np.maximum(lo - V, V - hi).max(1)
        res = np.abs(np.take_along_axis(V, idx, 1) - bnd).max(1)
        smu = (self._w_side[hsub, :wm] * mu).min(1)
        ok = (viol <= TOL_PRIMAL) & (res <= TOL_PRIMAL) & (smu >= -TOL_DUAL * (1.0 + np.abs(mu).max(1)))
        return Y, V, mu, ok, wm

    def _pdas_update(self, hf, V, mu, wm) -> NDArray[np.bool_]:
        """Primal-dual active-set step for horizons ``hf``; returns which got a new, admissible W."""
        k, L1, dummy = hf.size, self._L1, self._dummy
        sign = np.zeros((k, L1))
        rows = np.arange(k)[:, None]
        if wm:
            idx = self._w_idx[hf, :wm]
            sign[rows, idx] = self._w_side[hf, :wm]
            sign[:, dummy] = 0.0
            old = sign.copy()
            mufull = np.zeros((k, L1))
            mufull[rows, idx] = mu
            sign *= sign * mufull > -TOL_DUAL * (1.0 + np.abs(mu).max(1))[:, None]
        else:
            old = None
        lo, hi = self._lo[hf], self._hi[hf]
        free = sign == 0.0
        sign += free & (V - hi > TOL_PRIMAL)
        sign -= free & (lo - V > TOL_PRIMAL)
        cnt = np.count_nonzero(sign, axis=1)
        order = np.argsort(sign == 0.0, axis=1, kind="stable")[:, : self._Wc]
        side = np.take_along_axis(sign, order, 1)
        pad = side == 0.0
        idx = np.where(pad, dummy, order)
        side[pad] = 1.0
        go = (cnt <= self._cap[hf]) & (cnt > 0)
        if old is not None:
            go &= ~np.all(sign == old, axis=1)
        hg = hf[go]
        self._w_cnt[hg] = cnt[go]
        self._w_idx[hg] = idx[go]
        self._w_side[hg] = side[go]
        self._w_bidx[hg] = idx[go] + L1 * (side[go] > 0)
        self._map_ok[hg] = False
        return go

    def _linear_terms(self, rr: NDArray[np.float64]) -> NDArray[np.float64]:
        """f_N for every horizon: F[:, N] = -2 sum_{j<=N} Phi_j' Q r_j; shape (D, N_max+1)."""
        s = (self.cond.PhiQ.reshape(self._D, self._Nm + 1, self._n) * rr[None]).sum(2)
        return -2.0 * np.cumsum(s, axis=1)

    def _set_active_set(self, h: int, lam: NDArray[np.float64], dq: _DaqpHorizon) -> None:
        """Store DAQP's optimal active set as the warm start of horizon index ``h``."""
        act = np.flatnonzero(lam)
        vi = dq.to_vals[act]
        keep = vi >= 0
        vi, sd = vi[keep], np.sign(lam[act][keep])
        c = vi.size
        if c > self._cap[h]:
            c = 0
        self._w_cnt[h] = c
        self._w_idx[h] = self._dummy
        self._w_side[h] = 1.0
        self._w_idx[h, :c] = vi[:c]
        self._w_side[h, :c] = sd[:c]
        self._w_bidx[h] = self._w_idx[h] + self._L1 * (self._w_side[h] > 0)
        self._map_ok[h] = c == 0

    def _solve_daqp(self, h, F, tb, rr, x, Y, i) -> int:
        """DAQP on horizon index ``h``; writes Y[i] and returns the status code."""
        N = h + 1
        d = self._n + N * self._m
        dq = self._daqp[h]
        dq.bl[dq.tube_pos] = tb
        dq.bu[dq.eq_pos] = rr[N]
        dq.bl[dq.eq_pos] = rr[N]
        f = np.ascontiguousarray(F[:d, N])
        dq.model.update(f=f, bupper=dq.bu, blower=dq.bl)
        y, _, flag, info = dq.model.solve()
        if flag not in (DAQP_OPTIMAL, DAQP_INFEASIBLE):
            logger.debug("axis %s N=%d: DAQP exit flag %d, retrying cold", self.qp.name, N, flag)
            self.counts["daqp-cold"] += 1
            dq.model.update(sense=dq.sense)
            y, _, flag, info = dq.model.solve()
        if flag == DAQP_OPTIMAL and np.all(np.isfinite(y)):
            Y[i, :d] = y
            Y[i, d:] = 0.0
            self._set_active_set(h, info["lam"], dq)
            self.counts["daqp"] += 1
            return _ST_DAQP
        if flag == DAQP_INFEASIBLE:
            self.counts["daqp-infeasible"] += 1
            dq.model.update(sense=dq.sense)  # a stale working set is a poor start for the next solve
            if self.settings.certificates:
                ta = perf_counter()
                self._make_certificate(h, x, tb, rr)
                self.times["certgen"] += perf_counter() - ta
            return _ST_INFEASIBLE
        logger.warning("axis %s N=%d: DAQP failed with exit flag %d (cold retry too)", self.qp.name, N, flag)
        self.counts["solver-error"] += 1
        dq.model.update(sense=dq.sense)
        return _ST_ERROR

    # ------------------------------------------------------------------ certificates
    def _cert_static(self, h: int) -> tuple:
        """Static rows of the Farkas system of horizon index h (built on first use)."""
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
        dn_c = np.flatnonzero(np.isfinite(lo) & ~tube)
        dn_t = np.flatnonzero(tube)
        Gt = np.concatenate(
            [c.Mv[up, :d].T, -c.Mv[dn_c, :d].T, -c.Mv[dn_t, :d].T, c.Phi[N][:, :d].T], axis=1
        )  # (d, nlam + n): columns are the one-sided rows g_k (g_k' y <= c_k) and C'
        got = (up, dn_c, dn_t, np.ascontiguousarray(Gt))
        self._cert_data[h] = got
        return got

    def _make_certificate(self, h: int, x, tb, rr) -> None:
        """Minimum-norm Farkas certificate of horizon index h at (x, r), by DAQP; stored if it proves.

        Solves  min 1/2 ||(lambda, nu)||^2  s.t.  sum_k lambda_k g_k + C' nu = 0,  c' lambda + r_N' nu <= -1,
        lambda >= 0, which is feasible iff the horizon's QP is infeasible.
        """
        self._cert_ok[h] = False
        if not np.all(np.isfinite(self._ebox)):
            return
        c = self.cond
        N = h + 1
        up, dn_c, dn_t, Gt = self._cert_static(h)
        d, nv = Gt.shape
        nl = nv - self._n
        rN = rr[N]
        cvec = np.r_[c.hi_common[up], -c.lo_common[dn_c], -tb, rN]
        A = np.vstack([Gt, cvec[None, :]])
        bu = np.r_[np.full(nl, np.inf), np.full(self._n, np.inf), np.zeros(d), -1.0]
        bl = np.r_[np.zeros(nl), np.full(self._n, -np.inf), np.zeros(d), -np.inf]
        sense = np.zeros(bu.size, dtype=np.int32)
        sense[nv : nv + d] = 5
        sol, _, flag, _ = daqp.solve(np.eye(nv), np.zeros(nv), A, bu, bl, sense, primal_tol=1e-12, eps_prox=0.0)
        if flag != DAQP_OPTIMAL or not np.all(np.isfinite(sol)):
            logger.debug("axis %s N=%d: no Farkas certificate (DAQP flag %d)", self.qp.name, N, flag)
            return
        lam = np.maximum(sol[:nl], 0.0)
        nu = sol[nl:]
        rho = Gt @ np.r_[lam, nu]
        nu_, nc = up.size, dn_c.size
        c0 = float(c.hi_common[up] @ lam[:nu_] - c.lo_common[dn_c] @ lam[nu_ : nu_ + nc])
        lt = lam[nu_ + nc :]
        rz = np.abs(rho[: self._n])
        rvv = np.abs(rho[self._n :])
        nzv = rvv > 0.0
        rv = float(rvv[nzv] @ self._vmax[: rvv.size][nzv]) if nzv.any() else 0.0
        self._cert_c0[h], self._cert_lt[h], self._cert_nu[h] = c0, lt, nu
        self._cert_rz[h], self._cert_rv[h] = rz, rv
        sl = slice(h, h + 1)
        margin, scale = self._cert_margin(sl, np.array([h]), x, tb, rr)
        self._cert_ok[h] = bool(margin[0] < -TOL_CERT * (1.0 + scale[0]))

    # ------------------------------------------------------------------ outputs
    def _outputs(self, hs, sel, rr, Y, status, t0, own_time) -> list[HorizonSolution]:
        n, m, Nm = self._n, self._m, self._Nm
        Hn = hs.size
        feas = status <= _ST_DAQP
        Y[~feas] = 0.0
        V = Y @ self._MvT
        Z = V[:, : self._nr].reshape(Hn, Nm + 1, n)
        dz = Z - rr
        Jz = ((dz.reshape(-1, n) @ self._Q).reshape(dz.shape) * dz).sum(2)
        U = Y[:, n:].reshape(Hn, Nm, m)
        Ju = ((U.reshape(-1, m) @ self._R).reshape(U.shape) * U).sum(2)
        J = np.einsum("hj,hj->h", Jz, self._smask[sel]) + np.einsum("hj,hj->h", Ju, self._vmask[sel])
        bad = feas & ~np.isfinite(J)
        if bad.any():
            logger.warning("axis %s: non-finite plan for horizons %s", self.qp.name, (hs[bad] + 1).tolist())
            status[bad] = _ST_ERROR
            self.counts["solver-error"] += int(bad.sum())
        total = perf_counter() - t0
        if own_time is None:
            share = [total / Hn] * Hn
        else:
            base = (total - float(own_time.sum())) / Hn
            share = (base + own_time).tolist()
        out = []
        st_list = status.tolist()
        J_list = J.tolist()
        for i, N in enumerate((hs + 1).tolist()):
            s = st_list[i]
            if s <= _ST_DAQP:
                out.append(HorizonSolution(N, True, J_list[i], Z[i, : N + 1], U[i, :N], _STATUS_TEXT[s], share[i]))
            else:
                out.append(HorizonSolution(N, False, math.inf, None, None, _STATUS_TEXT[s], share[i]))
        return out
