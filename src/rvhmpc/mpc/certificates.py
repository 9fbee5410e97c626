"""Farkas certificates of infeasibility for the "daqp" backend of the fast layer.

A horizon that DAQP found infeasible at two consecutive calls gets a certificate (lambda >= 0, nu) with
lambda' G + nu' C = rho ~ 0 (G: one-sided inequality rows g_k' y <= c_k -- upper bounds, negated lower
bounds, negated tube rows; C: terminal rows C y = r_N). It proves the horizon infeasible again at (x, r) iff

    lambda' c(x) + nu' r_N + |rho|' ybound(x) < 0,

a dot product per horizon (:meth:`FarkasCertificates.margins`); the |rho| term makes the proof rigorous
despite rounding (|y| is bounded on the feasible set through the tube, |z_0| <= |x| + ebox, and the input
box, |v| <= vmax). The margin is affine in the features phi = [1, E_H x - E_h (p), r_N (n), |x| + ebox (n)],
so a certificate is stored as weights on phi. It does not involve the cost (nor any approach slope).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.condensed import CondensedAxis
from rvhmpc.mpc.daqp_qp import DAQP_OPTIMAL
from rvhmpc.mpc.tolerances import TOL_CERT

__all__ = ["FarkasCertificates"]

logger = logging.getLogger(__name__)


@dataclass
class _CertModel:
    """Static rows of the Farkas QP of one horizon and its persistent DAQP workspace."""

    n_up: int
    n_dn: int
    Gt: NDArray[np.float64]
    cstat: NDArray[np.float64]
    A: NDArray[np.float64]
    bu: NDArray[np.float64]
    bl: NDArray[np.float64]
    sense: NDArray[np.int32]
    model: daqp.Model | None = None


class FarkasCertificates:
    """Stored certificates of every horizon of one axis (index N - 1).

    Parameters
    ----------
    cond : CondensedAxis
    ebox : (n,) ndarray    max |e_i| over E (certificates are disabled if not finite).
    vmax : (N_max m,) ndarray   max |v| of the input box.
    """

    def __init__(self, cond: CondensedAxis, ebox: NDArray[np.float64], vmax: NDArray[np.float64]) -> None:
        self.cond = cond
        self.ebox = ebox
        self.vmax = vmax
        Nm, n, p = cond.N_max, cond.n, cond.p
        self.ok = np.zeros(Nm, dtype=bool)
        self.weights = np.zeros((Nm, 1 + p + 2 * n))
        self._phi = np.ones((Nm, 1 + p + 2 * n))
        self._models: dict[int, _CertModel] = {}

    def reset(self) -> None:
        """Forget every certificate and the Farkas QPs' DAQP workspaces (as constructed)."""
        self.ok[:] = False
        self.weights[:] = 0.0
        self._models.clear()

    def margins(
        self, sel, hs: NDArray[np.intp], x, tb, rr
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(margin, scale) of the certificates of horizon indices ``hs`` (``sel`` selects their rows)."""
        ph = self._phi[: hs.size]
        p, n = self.cond.p, self.cond.n
        ph[:, 1 : 1 + p] = tb
        ph[:, 1 + p : 1 + p + n] = rr[hs + 1]
        ph[:, 1 + p + n :] = np.abs(x) + self.ebox
        w = self.weights[sel]
        return np.einsum("hf,hf->h", w, ph), np.einsum("hf,hf->h", np.abs(w), np.abs(ph))

    def _model(self, h: int) -> _CertModel:
        """Farkas QP of horizon index h: variables (lambda >= 0, nu); the d_N rows of
        sum_k lambda_k g_k + C' nu = 0 (equalities) and one row c' lambda + r_N' nu <= -1."""
        got = self._models.get(h)
        if got is not None:
            return got
        c, n, m = self.cond, self.cond.n, self.cond.m
        N = h + 1
        d = n + N * m
        tube = np.zeros(c.L1, dtype=bool)
        tube[c.toff : c.dummy] = True
        up = np.flatnonzero(np.isfinite(c.hi[h]) & ~tube)
        dn = np.flatnonzero(np.isfinite(c.lo[h]) & ~tube)
        Gt = np.concatenate([c.Mv[up, :d].T, -c.Mv[dn, :d].T, -c.Mv[tube, :d].T, c.Phi[N][:, :d].T], axis=1)
        nv = Gt.shape[1]
        nl = nv - n
        got = _CertModel(
            n_up=up.size,
            n_dn=dn.size,
            Gt=np.ascontiguousarray(Gt),
            cstat=np.concatenate([c.hi_common[up], -c.lo_common[dn]]),
            A=np.ascontiguousarray(np.vstack([Gt, np.zeros((1, nv))])),
            bu=np.concatenate([np.full(nv, np.inf), np.zeros(d), [-1.0]]),
            bl=np.concatenate([np.zeros(nl), np.full(n, -np.inf), np.zeros(d), [-np.inf]]),
            sense=np.zeros(nv + d + 1, dtype=np.int32),
        )
        got.sense[nv : nv + d] = 5
        self._models[h] = got
        return got

    def make(self, h: int, x, tb, rr, name: str = "") -> bool:
        """Minimum-norm certificate of horizon index h at (x, r), by DAQP; stored (and True) if it proves.

        Solves min 1/2 ||(lambda, nu)||^2 s.t. sum_k lambda_k g_k + C' nu = 0, c' lambda + r_N' nu <= -1,
        lambda >= 0, feasible iff the horizon's QP is infeasible.
        """
        self.ok[h] = False
        if not np.all(np.isfinite(self.ebox)):
            return False
        n, N = self.cond.n, h + 1
        cm = self._model(h)
        nv = cm.Gt.shape[1]
        nl = nv - n
        cm.A[-1, : cm.n_up + cm.n_dn] = cm.cstat
        cm.A[-1, cm.n_up + cm.n_dn : nl] = -tb
        cm.A[-1, nl:] = rr[N]
        if cm.model is None:
            cm.model = daqp.Model()
            cm.model.setup(np.eye(nv), np.zeros(nv), cm.A, cm.bu, cm.bl, cm.sense)
            cm.model.settings = {"primal_tol": 1e-12, "eps_prox": 0.0, "iter_limit": 20 * nv}
        else:
            cm.model.update(A=cm.A)
        sol, _, flag, _ = cm.model.solve()
        if flag != DAQP_OPTIMAL or not math.isfinite(float(sol.sum())):
            logger.debug("axis %s N=%d: no Farkas certificate (DAQP flag %d)", name, N, flag)
            cm.model.update(sense=cm.sense)
            return False
        lam = np.maximum(sol[:nl], 0.0)
        sol[:nl] = lam
        rho = cm.Gt @ sol
        rv = np.abs(rho[n:])
        nz = rv > 0.0
        rvs = float(rv[nz] @ self.vmax[: rv.size][nz]) if nz.any() else 0.0
        p = self.cond.p
        w = self.weights[h]
        w[0] = float(cm.cstat @ lam[: cm.n_up + cm.n_dn]) + rvs
        w[1 : 1 + p] = -lam[cm.n_up + cm.n_dn :]
        w[1 + p : 1 + p + n] = sol[nl:]
        w[1 + p + n :] = np.abs(rho[:n])
        margin, scale = self.margins(slice(h, h + 1), np.array([h]), x, tb, rr)
        self.ok[h] = bool(margin[0] < -TOL_CERT * (1.0 + scale[0]))
        return bool(self.ok[h])

    def nbytes(self) -> int:
        return int(self.weights.nbytes + self._phi.nbytes + self.ok.nbytes)
