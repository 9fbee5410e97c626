"""Reference per-horizon solver: the sparse QP of eq. (6)-(7) solved by Clarabel (interior point).

This is the correct, readable path that the fast layer (:mod:`rvhmpc.mpc.fast`) is tested against. The
decision vector is y = [z_0, ..., z_N, v_0, ..., v_{N-1}] (the dynamics kept as equality rows); see
:mod:`rvhmpc.mpc.types` for the problem. Clarabel minimises 1/2 y'Py + q'y s.t. A y + s = b, s in K.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from rvhmpc.mpc.types import AxisQP, HorizonSolution

__all__ = ["ReferenceSolver", "check_inputs"]

#: Clarabel tolerances (tighter than its defaults, so inputs agree with the exact layer to ~1e-7).
CLARABEL_TOL = 1e-10


def check_inputs(qp: AxisQP, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int]) -> tuple:
    """Validate (x, r, horizons) for ``qp``; returns float arrays and a tuple of ints.

    Raises
    ------
    ValueError
        Naming ``x``, ``r`` or ``horizons`` and what is wrong with it.
    """
    x = np.asarray(x, dtype=float)
    r = np.asarray(r, dtype=float)
    if x.shape != (qp.n,):
        raise ValueError(f"x: expected shape ({qp.n},) for axis {qp.name!r}, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"x: state of axis {qp.name!r} contains NaN or inf")
    if r.ndim != 2 or r.shape[1] != qp.n or r.shape[0] < qp.N_max + 1:
        raise ValueError(
            f"r: expected a reference of shape (N_max + 1, n) = ({qp.N_max + 1}, {qp.n}) for axis "
            f"{qp.name!r} (r[j] = r(k + j)), got {r.shape}"
        )
    if not np.all(np.isfinite(r[: qp.N_max + 1])):
        raise ValueError(f"r: reference of axis {qp.name!r} contains NaN or inf")
    hs = tuple(int(N) for N in horizons)
    for N in hs:
        if not 1 <= N <= qp.N_max:
            raise ValueError(f"horizons: {N} is outside [1, N_max={qp.N_max}]")
    return x, r, hs


class ReferenceSolver:
    """Clarabel on the sparse per-horizon problem; one independent solve per horizon.

    Parameters
    ----------
    qp : AxisQP
    tube : bool
        True: z_0 is a decision variable with x in z_0 + E (eq. 7b). False: z_0 = x (the non-robust
        baselines of Fig. 2; give ``qp`` untightened bounds).
    terminal : bool
        True: terminal equality z_N = r_N (eq. 7f). False: none (the nominal MPC baseline).
    """

    def __init__(self, qp: AxisQP, *, tube: bool = True, terminal: bool = True) -> None:
        import clarabel  # noqa: F401  (fail early with a clear ImportError)

        self.qp = qp
        self.tube = tube
        self.terminal = terminal

    def solve(
        self, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int]
    ) -> list[HorizonSolution]:
        """See :class:`rvhmpc.mpc.types.HorizonSolver`."""
        x, r, hs = check_inputs(self.qp, x, r, horizons)
        return [self._solve_one(x, r, N) for N in hs]

    def _solve_one(self, x: NDArray[np.float64], r: NDArray[np.float64], N: int) -> HorizonSolution:
        import clarabel

        qp = self.qp
        n, m = qp.n, qp.m
        nz, nv = (N + 1) * n, N * m
        t0 = time.perf_counter()
        # Cost: sum (z_j - r_j)' Q (z_j - r_j) + sum v' R v = 1/2 y' P y + q' y + c
        P = sp.block_diag([sp.kron(sp.eye(N + 1), 2 * qp.Q), sp.kron(sp.eye(N), 2 * qp.R)], format="csc")
        q = np.concatenate([(-2 * r[: N + 1] @ qp.Q.T).ravel(), np.zeros(nv)])
        c = float(np.einsum("ij,jk,ik->", r[: N + 1], qp.Q, r[: N + 1]))
        # Equalities: z_{j+1} - A z_j - B v_j = 0 and z_N = r_N.
        Sz = sp.kron(sp.eye(N, N + 1, k=1), sp.eye(n)) - sp.kron(sp.eye(N, N + 1), qp.A)
        Sv = -sp.kron(sp.eye(N), qp.B)
        eq_rows = [sp.hstack([Sz, Sv])]
        eq_rhs = [np.zeros(N * n)]
        if self.terminal:
            eq_rows.append(sp.hstack([sp.csr_matrix((n, N * n)), sp.eye(n), sp.csr_matrix((n, nv))]))
            eq_rhs.append(r[N])
        G_rows: list = []
        g_rows: list = []
        if self.tube:  # x in z_0 + E  <=>  -E_H z_0 <= E_h - E_H x
            G_rows.append(sp.hstack([-qp.E_H, sp.csr_matrix((qp.E_H.shape[0], nz - n + nv))]))
            g_rows.append(qp.E_h - qp.E_H @ x)
        else:  # z_0 = x
            eq_rows.append(sp.hstack([sp.eye(n, nz), sp.csr_matrix((n, nv))]))
            eq_rhs.append(x)
        Aeq = sp.vstack(eq_rows)
        beq = np.concatenate(eq_rhs)
        Iz = sp.hstack([sp.eye(N * n, nz), sp.csr_matrix((N * n, nv))])  # z_0..z_{N-1}
        Iv = sp.hstack([sp.csr_matrix((nv, nz)), sp.eye(nv)])
        for I, lo, hi, cnt in ((Iz, qp.z_lo, qp.z_hi, N), (Iv, qp.v_lo, qp.v_hi, N)):
            hi_t, lo_t = np.tile(hi, cnt), np.tile(lo, cnt)
            up, dn = np.isfinite(hi_t), np.isfinite(lo_t)
            I = I.tocsr()
            if up.any():
                G_rows.append(I[up])
                g_rows.append(hi_t[up])
            if dn.any():
                G_rows.append(-I[dn])
                g_rows.append(-lo_t[dn])
        G = sp.vstack(G_rows) if G_rows else sp.csr_matrix((0, nz + nv))
        g = np.concatenate(g_rows) if g_rows else np.zeros(0)
        A = sp.vstack([Aeq, G], format="csc")
        b = np.concatenate([beq, g])
        cones = [clarabel.ZeroConeT(Aeq.shape[0]), clarabel.NonnegativeConeT(G.shape[0])]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = CLARABEL_TOL
        settings.tol_feas = settings.tol_ktratio = CLARABEL_TOL
        settings.max_iter = 200
        sol = clarabel.DefaultSolver(sp.triu(P, format="csc"), q, A, b, cones, settings).solve()
        dt = time.perf_counter() - t0
        status = str(sol.status)
        if sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
            y = np.asarray(sol.x)
            z = y[:nz].reshape(N + 1, n)
            v = y[nz:].reshape(N, m)
            cost = float(0.5 * y @ (P @ y) + q @ y + c)
            if np.all(np.isfinite(y)):
                return HorizonSolution(N, True, max(cost, 0.0), z, v, "optimal", dt)
        label = "infeasible" if "Infeasible" in status else f"solver-error ({status})"
        return HorizonSolution(N, False, float("inf"), None, None, label, dt)
