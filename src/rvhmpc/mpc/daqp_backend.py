"""The "daqp" backend of the fast layer: stored certificates, batched verification of stored active sets,
DAQP for the rest (an independent path to the compiled kernel, used to cross-check it).

Algorithm of one call (candidate horizons stacked along a leading axis):

1. **Infeasibility certificates** (:mod:`rvhmpc.mpc.certificates`): a stored Farkas certificate that still
   proves a horizon infeasible settles it.
2. **Guess and verify (batched, when more than ``direct_max`` horizons are pending).** The
   equality-constrained optimum y0_N = G_N r^N (+ Gx_N x with the tube-offset term) of all horizons is one
   matrix product. Each horizon keeps its
   last optimal active set W (rows of the value vector with a side) and the matrices K = (A_W P A_W')^{-1},
   P A_W'. The KKT point with W active is y = y0 - P A_W' mu, mu = K (A_W y0 - b_W); it is the QP optimum
   iff it is primal feasible, the rows of W sit at their bounds and the multipliers have the right sign
   (``TOL_PRIMAL``, ``TOL_DUAL``). W = {} yields the "unconstrained-optimal" plans.
3. **DAQP** (:mod:`rvhmpc.mpc.daqp_qp`) for every horizon still open, one persistent model per horizon
   (DAQP's own warm start); its optimal active set becomes the horizon's W for step 2; a horizon found
   infeasible at two consecutive calls gets a certificate.

Costs are evaluated from the plan, sum ||z_j - r^N_j||_Q^2 + ||v_j||_R^2 (+ ||x - z_0||_Qe^2), with no
cancellation error.
"""

from __future__ import annotations

import math
from time import perf_counter

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.backends import BackendResult, stage_references
from rvhmpc.mpc.certificates import FarkasCertificates
from rvhmpc.mpc.condensed import CondensedAxis
from rvhmpc.mpc.daqp_qp import DaqpHorizon, setup_daqp, solve_daqp
from rvhmpc.mpc.kernel_data import tube_halfwidths
from rvhmpc.mpc.stats import SolverStats
from rvhmpc.mpc.status import HorizonStatus as S
from rvhmpc.mpc.tolerances import TOL_CERT, TOL_DUAL, TOL_PRIMAL
from rvhmpc.mpc.types import AxisQP

__all__ = ["DaqpBackend"]


class DaqpBackend:
    """numpy/DAQP backend of one axis (see the module docstring).

    Counters: "certificate", "verified", "daqp", "daqp-infeasible", "daqp-cold", "solver-error".
    Stages: "certificate", "build", "verify", "daqp", "certgen", "output".
    """

    name = "daqp"

    def __init__(
        self,
        qp: AxisQP,
        cond: CondensedAxis,
        direct_max: int = 4,
        certificates: bool = True,
        iter_limit: int = 2000,
    ) -> None:
        c = cond
        self.qp, self.cond = qp, c
        self.direct_max, self.certificates, self._iter_limit = direct_max, certificates, iter_limit
        self.stats = SolverStats(("certificate", "build", "verify", "daqp", "certgen", "output"))
        n, m, Nm = c.n, c.m, c.N_max
        self._n, self._m, self._Nm, self._D, self._L1 = n, m, Nm, c.D, c.L1
        self._EH = np.ascontiguousarray(qp.E_H, dtype=float)
        self._Eh = np.asarray(qp.E_h, dtype=float).reshape(-1)
        self._Lq = np.linalg.cholesky(0.5 * (qp.Q + np.transpose(qp.Q)))  # x'Qx = ||x @ Lq||^2
        self._Lr = np.linalg.cholesky(0.5 * (qp.R + np.transpose(qp.R)))
        self._Qe = np.array(c.Qe) if c.has_qe else None
        self._Qt = np.array(c.Qt) if c.has_qt else None
        Ns, js = np.arange(1, Nm + 1)[:, None], np.arange(Nm + 1)[None, :]
        self._tmask = ((js >= Ns - c.Nt) & (js < Ns)).astype(float)  # terminal phase of horizon h + 1
        self._lo, self._hi = np.array(c.lo), np.array(c.hi)  # writable: tube entries set per call
        self._bnd2 = np.concatenate([c.lo_common, c.hi_common])  # lower | upper bound of each row
        stage = np.repeat(np.arange(Nm + 1), n)
        self._zmask = (stage[None, :] <= np.arange(1, Nm + 1)[:, None]).astype(float)  # j <= N
        vstage = np.repeat(np.arange(Nm), m)
        self._umask = (vstage[None, :] < np.arange(1, Nm + 1)[:, None]).astype(float)  # i < N
        self._cap = np.arange(1, Nm + 1) * m  # LICQ bound on |W|
        self._ar = np.arange(Nm * m + 1)
        Wc = Nm * m
        self._w_cnt = np.zeros(Nm, dtype=np.intp)
        self._w_idx = np.full((Nm, Wc), c.dummy, dtype=np.intp)
        self._w_side = np.ones((Nm, Wc))
        self._w_bidx = np.full((Nm, Wc), c.dummy, dtype=np.intp)
        self._K = np.zeros((Nm, Wc, Wc))
        self._PAt = np.zeros((Nm, c.D, Wc))
        self._ext = np.zeros(Nm, dtype=np.intp)  # extent of the non-zero data in K, PAt
        self._map_ok = np.ones(Nm, dtype=bool)
        self._w_bad = np.zeros(Nm, dtype=bool)
        self._last_infeasible = np.zeros(Nm, dtype=bool)
        ebox = tube_halfwidths(self._EH, self._Eh)
        vabs = np.maximum(np.abs(np.asarray(qp.v_lo, float)), np.abs(np.asarray(qp.v_hi, float))).reshape(m)
        self.certs = FarkasCertificates(c, ebox, np.tile(vabs, Nm))
        self.daqp = [setup_daqp(c, N, iter_limit=iter_limit, name=qp.name) for N in range(1, Nm + 1)]

    # ------------------------------------------------------------------ the call
    def solve(self, hs, x, rf, sf) -> BackendResult:
        t0 = perf_counter()
        Hn, n = hs.size, self._n
        rr = rf.reshape(-1, n)
        tb = self._EH @ x - self._Eh
        status = np.zeros(Hn, dtype=np.int64)
        Y = np.zeros((Hn, self._D))
        RFN = stage_references(rf, sf, hs + 1, n)
        t1 = perf_counter()
        npend = Hn
        if self.certificates and self.certs.ok[hs].any():  # 1. stored certificates
            margin, scale = self.certs.margins(hs, hs, x, tb, rr)
            proven = self.certs.ok[hs] & (margin < -TOL_CERT * (1.0 + scale))
            status[proven] = S.INFEASIBLE
            self.stats.counts["certificate"] += int(proven.sum())
            npend -= int(proven.sum())
        t2 = perf_counter()
        self.stats.add_time("certificate", t2 - t1)
        batched = npend > self.direct_max
        if batched:  # 2. guess and verify
            self._batched(hs, x, RFN, tb, status, Y)
        own = np.zeros(Hn)
        for i in np.flatnonzero(status == S.PENDING).tolist():  # 3. DAQP
            ta = perf_counter()
            status[i] = self._solve_daqp(int(hs[i]), RFN[i], tb, rr, x, Y, i, batched)
            own[i] = perf_counter() - ta
        self.stats.add_time("daqp", float(own.sum()))
        self._last_infeasible[hs] = status == S.INFEASIBLE
        t3 = perf_counter()
        cost, Z, U = self._outputs(hs, x, RFN, Y, status)
        self.stats.add_time("output", perf_counter() - t3)
        total = perf_counter() - t0
        return BackendResult(status, cost, Z, U, (total - own.sum()) / Hn + own)

    def _batched(self, hs, x, RFN, tb, status, Y) -> None:
        """Step 2 for the pending horizons; fills ``Y`` and ``status`` of the verified ones."""
        t1 = perf_counter()
        c = self.cond
        self._lo[:, c.toff : c.dummy] = tb
        self._bnd2[c.toff : c.dummy] = tb
        pos = np.flatnonzero(status == S.PENDING)
        hidx = hs[pos]
        Y0p = np.einsum("hdr,hr->hd", c.G[hidx], RFN[pos])
        if c.has_qe:
            Y0p += c.Gx[hidx] @ x
        need = ~self._map_ok[hidx]
        if need.any():
            self._build(np.unique(hidx[need]))
        t2 = perf_counter()
        self.stats.add_time("build", t2 - t1)
        Yv, ok = self._verify(hidx, Y0p, Y0p @ c.MvT)
        if ok.any():
            good = pos[ok]
            Y[good] = Yv[ok]
            status[good] = np.where(self._w_cnt[hidx[ok]] == 0, S.UNCONSTRAINED, S.OPTIMAL)
            self.stats.counts["verified"] += int(ok.sum())
        self.stats.add_time("verify", perf_counter() - t2)

    def _build(self, hb: NDArray[np.intp]) -> None:
        """K = (A_W P A_W')^{-1} and P A_W' for horizons ``hb`` (batched). K and PAt are zero outside their
        leading ``ext[h]`` block; rows between |W| and ext of K are an identity block (multiplier 0)."""
        cnt = self._w_cnt[hb]
        wm = int(cnt.max())
        self._w_bad[hb] = False
        self._map_ok[hb] = True
        if wm == 0:
            return
        Aw = self.cond.Mv[self._w_idx[hb, :wm]]  # (k, wm, D); padding rows index the zero dummy row
        PAt = np.matmul(self.cond.P[hb], Aw.transpose(0, 2, 1))
        Smat = np.matmul(Aw, PAt)
        Smat.reshape(hb.size, -1)[:, :: wm + 1] += self._ar[:wm] >= cnt[:, None]
        try:
            K = np.linalg.inv(Smat)
        except np.linalg.LinAlgError:
            K = np.zeros_like(Smat)
            for i in range(hb.size):
                try:
                    K[i] = np.linalg.inv(Smat[i])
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
        flat = self._w_idx[hsub, :wm] + (np.arange(k) * self._L1)[:, None]
        bnd = self._bnd2[self._w_bidx[hsub, :wm]]
        e = V0.ravel()[flat] - bnd
        mu = np.matmul(self._K[hsub, :wm, :wm], e[:, :, None])[:, :, 0]
        Y = Y0 - np.matmul(self._PAt[hsub, :, :wm], mu[:, :, None])[:, :, 0]
        V = Y @ self.cond.MvT
        viol = np.maximum(np.maximum(lo - V, V - hi).max(1), np.abs(V.ravel()[flat] - bnd).max(1))
        smu = self._w_side[hsub, :wm] * mu
        ok = (viol <= TOL_PRIMAL) & (smu.min(1) >= -TOL_DUAL * (1.0 + np.abs(mu).max(1)))
        return Y, ok & ~self._w_bad[hsub]

    def _set_active_set(self, h: int, lam: NDArray[np.float64], dq: DaqpHorizon) -> None:
        """Store DAQP's optimal active set as the warm start of horizon index ``h``."""
        act = np.flatnonzero(lam[: dq.n_ineq])
        if act.size > self._cap[h]:
            act = act[:0]
        c, dummy = act.size, self.cond.dummy
        self._w_cnt[h] = c
        self._w_idx[h, :c] = dq.to_vals[act]
        self._w_idx[h, c:] = dummy
        self._w_side[h, :c] = np.sign(lam[act])
        self._w_side[h, c:] = 1.0
        self._w_bidx[h] = self._w_idx[h] + self._L1 * (self._w_side[h] > 0)
        self._map_ok[h] = c == 0

    def _solve_daqp(self, h, rfN, tb, rr, x, Y, i, record: bool) -> int:
        """DAQP on horizon index ``h``; writes Y[i]; ``record``: keep its active set for step 2."""
        dq = self.daqp[h]
        out = solve_daqp(dq, rfN, tb, rr[h + 1], x, self.qp.name)
        counts = self.stats.counts
        if out.cold_retry:
            counts["daqp-cold"] += 1
        if out.optimal:
            Y[i, : out.y.size] = out.y
            if record:
                self._set_active_set(h, out.lam, dq)
            counts["daqp"] += 1
            return S.OPTIMAL_DAQP if out.lam[: dq.n_ineq].any() else S.UNCONSTRAINED
        if out.infeasible:
            counts["daqp-infeasible"] += 1
            if self.certificates and self._last_infeasible[h]:
                ta = perf_counter()
                self.certs.make(h, x, tb, rr, self.qp.name)
                self.stats.add_time("certgen", perf_counter() - ta)
            return S.INFEASIBLE
        counts["solver-error"] += 1
        return S.ERROR

    def _outputs(self, hs, x, RFN, Y, status):
        """Costs against r^N (with the tube-offset term at ``x``) and the plans (Z, U) of the optimal
        horizons."""
        n, m, Nm, Hn = self._n, self._m, self._Nm, hs.size
        feas = (status >= S.UNCONSTRAINED) & (status <= S.OPTIMAL_DAQP)
        Y[~feas] = 0.0
        V = Y @ self.cond.MvT
        Zf = V[:, : (Nm + 1) * n]
        dz = ((Zf - RFN).reshape(-1, n) @ self._Lq).reshape(Hn, -1)
        Uf = Y[:, n:]
        du = (Uf.reshape(-1, m) @ self._Lr).reshape(Hn, -1)
        J = np.einsum("hj,hj->h", dz * dz, self._zmask[hs]) + np.einsum("hj,hj->h", du * du, self._umask[hs])
        if self._Qe is not None:
            e0 = Zf[:, :n] - x
            J = J + np.einsum("hi,ij,hj->h", e0, self._Qe, e0)
        if self._Qt is not None:
            ez = (Zf - RFN).reshape(Hn, Nm + 1, n)
            J = J + np.einsum("hj,hji,ik,hjk->h", self._tmask[hs], ez, self._Qt, ez)
        bad = feas & ~np.isfinite(J)
        if bad.any():
            status[bad] = S.ERROR
            self.stats.counts["solver-error"] += int(bad.sum())
            feas &= ~bad
        J[~feas] = math.inf
        return J, Zf.reshape(Hn, Nm + 1, n), Uf.reshape(Hn, Nm, m)

    def reset_warm_start(self) -> None:
        self._w_cnt[:] = 0
        self._w_idx[:] = self.cond.dummy
        self._w_side[:] = 1.0
        self._w_bidx[:] = self.cond.dummy
        self._map_ok[:] = True
        self._w_bad[:] = False
        self._last_infeasible[:] = False
        self._K[:] = 0.0
        self._PAt[:] = 0.0
        self._ext[:] = 0
        self.certs.reset()
        # fresh DAQP workspaces: a reset working set is not guaranteed to reproduce a new model bit for bit
        self.daqp = [
            setup_daqp(self.cond, N, iter_limit=self._iter_limit, name=self.qp.name)
            for N in range(1, self._Nm + 1)
        ]

    def nbytes(self) -> int:
        own = sum(
            a.nbytes
            for a in (
                self._lo,
                self._hi,
                self._bnd2,
                self._zmask,
                self._umask,
                self._w_idx,
                self._w_side,
                self._w_bidx,
                self._K,
                self._PAt,
            )
        )
        dq = sum(h.bu.nbytes + h.bl.nbytes + h.PhiQm2.nbytes + 8 * self.cond.d(h.N) ** 2 for h in self.daqp)
        return int(self.cond.nbytes() + own + dq + self.certs.nbytes())
