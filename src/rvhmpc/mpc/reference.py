"""Reference per-horizon solver: the sparse QP of eq. (6)-(7) solved by Clarabel (interior point).

This is the correct, readable path that the fast layer (:mod:`rvhmpc.mpc.fast`) is tested against. The
decision vector is y = [z_0, ..., z_N, v_0, ..., v_{N-1}] (the dynamics kept as equality rows); see
:mod:`rvhmpc.mpc.types` for the problem, the approach slope and the tube-offset term ||x - z_0||_Qe^2
(as n extra variables e = x - z_0 with cost e'Qe e, see :func:`_with_offset`; absent with Qe = 0, when
the problem is exactly the paper's). Clarabel minimises 1/2 y'Py + q'y
s.t. A y + s = b, s in K.

Verdicts: ``Solved`` is optimal; ``AlmostSolved`` is accepted only if the returned point passes a KKT
check at ``ALMOST_TOL`` (primal residual, stationarity, complementarity), else it is a solver error;
"infeasible" is reported only on Clarabel's primal-infeasibility certificate (``PrimalInfeasible``);
anything else -- including ``AlmostPrimalInfeasible``, iteration limits and exceptions -- is
"solver-error (<status>)" (infeasible for the controller, never silently optimal). With
``CLARABEL_TOL`` the plans agree with the exact fast layer to 1e-7 in v_0: measured maximum 1.1e-7 over
~250 feasible instances on box tubes and 5e-8 over ~360 on the real tubes (landing-like states, with and
without approach slope); with the tube-offset weight Qe = 1000 Q, 3.1e-7 (z tube) and 2.8e-8 (x tube)
over ~190 feasible landing-like instances; the tests allow 1e-6. The gap comes from the interior-point
solution sitting ~1e-10 inside active bounds, amplified by multipliers up to ~1e4.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from rvhmpc.mpc.types import AxisQP, HorizonSolution, check_slope, stage_reference

log = logging.getLogger(__name__)

__all__ = ["ReferenceSolver", "check_inputs"]

#: Clarabel gap and feasibility tolerances (tighter than its defaults 1e-8).
CLARABEL_TOL = 1e-10
#: KKT tolerance at which an ``AlmostSolved`` point is accepted (relative to 1 + the data's magnitude).
ALMOST_TOL = 1e-7


def check_inputs(
    qp: AxisQP, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int]
) -> tuple:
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
        self, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int], slope=None
    ) -> list[HorizonSolution]:
        """See :class:`rvhmpc.mpc.types.HorizonSolver` (``slope``: the approach slope, None = zeros)."""
        x, r, hs = check_inputs(self.qp, x, r, horizons)
        s = None
        if slope is not None:
            s = check_slope(slope, self.qp.N_max, self.qp.n, self.qp.name)
            if not np.all(np.isfinite(s)):
                raise ValueError(f"slope: slope of axis {self.qp.name!r} contains NaN or inf")
        return [self._solve_one(x, r, s, N) for N in hs]

    def _problem(self, x: NDArray[np.float64], r: NDArray[np.float64], s, N: int) -> tuple:
        """Clarabel data (P, q, c, A, b, n_eq) of horizon N: min 1/2 y'Py + q'y + c, A y + s = b with the
        first ``n_eq`` rows equalities and the rest ``A_i y <= b_i``; y = [z_0..z_N, v_0..v_{N-1}] (+ e)."""
        qp = self.qp
        n, m = qp.n, qp.m
        nz, nv = (N + 1) * n, N * m
        rN = stage_reference(r, s, N)  # r^N_j = r_j + (N - j) s_j; r^N_N = r_N
        # Cost: sum (z_j - r^N_j)' Q_j (z_j - r^N_j) + sum v' R v = 1/2 y' P y + q' y + c (Q_j: stage_weight)
        if qp.has_terminal_phase:
            Qs = [qp.stage_weight(N, j) for j in range(N + 1)]
            P = sp.block_diag([*(2 * Qj for Qj in Qs), sp.kron(sp.eye(N), 2 * qp.R)], format="csc")
            q = np.concatenate([*(-2 * Qj @ rN[j] for j, Qj in enumerate(Qs)), np.zeros(nv)])
            c = float(sum(rN[j] @ Qj @ rN[j] for j, Qj in enumerate(Qs)))
        else:
            P = sp.block_diag([sp.kron(sp.eye(N + 1), 2 * qp.Q), sp.kron(sp.eye(N), 2 * qp.R)], format="csc")
            q = np.concatenate([(-2 * rN @ qp.Q.T).ravel(), np.zeros(nv)])
            c = float(np.einsum("ij,jk,ik->", rN, qp.Q, rN))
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
        for sel, lo, hi, cnt in ((Iz, qp.z_lo, qp.z_hi, N), (Iv, qp.v_lo, qp.v_hi, N)):
            hi_t, lo_t = np.tile(hi, cnt), np.tile(lo, cnt)
            up, dn = np.isfinite(hi_t), np.isfinite(lo_t)
            sel = sel.tocsr()
            if up.any():
                G_rows.append(sel[up])
                g_rows.append(hi_t[up])
            if dn.any():
                G_rows.append(-sel[dn])
                g_rows.append(-lo_t[dn])
        G = sp.vstack(G_rows) if G_rows else sp.csr_matrix((0, nz + nv))
        g = np.concatenate(g_rows) if g_rows else np.zeros(0)
        if qp.has_tube_offset and self.tube:  # with z_0 = x the term is zero
            P, q, Aeq, beq, G = _with_offset(qp.Qe, x, P, q, Aeq, beq, G)
        return P, q, c, sp.vstack([Aeq, G], format="csc"), np.concatenate([beq, g]), Aeq.shape[0]

    def _solve_one(self, x: NDArray[np.float64], r: NDArray[np.float64], s, N: int) -> HorizonSolution:
        import clarabel

        qp = self.qp
        n, m = qp.n, qp.m
        nz, nv = (N + 1) * n, N * m
        t0 = time.perf_counter()
        P, q, c, A, b, n_eq = self._problem(x, r, s, N)
        cones = [clarabel.ZeroConeT(n_eq), clarabel.NonnegativeConeT(A.shape[0] - n_eq)]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = CLARABEL_TOL
        settings.tol_feas = settings.tol_ktratio = CLARABEL_TOL
        settings.max_iter = 200
        try:
            sol = clarabel.DefaultSolver(sp.triu(P, format="csc"), q, A, b, cones, settings).solve()
        except Exception as exc:  # noqa: BLE001  (Clarabel raises on numerical breakdown: a solver error)
            log.warning("axis %s N=%d: Clarabel raised %s", qp.name, N, exc)
            return HorizonSolution(
                N,
                False,
                float("inf"),
                None,
                None,
                f"solver-error ({type(exc).__name__})",
                time.perf_counter() - t0,
            )
        dt = time.perf_counter() - t0
        st = sol.status
        y = np.asarray(sol.x, dtype=float)
        ok = st == clarabel.SolverStatus.Solved
        if st == clarabel.SolverStatus.AlmostSolved:
            ok = _kkt_ok(P, q, A, b, n_eq, y, np.asarray(sol.z, float))
            if not ok:
                log.warning(
                    "axis %s N=%d: Clarabel AlmostSolved fails the KKT check at %g", qp.name, N, ALMOST_TOL
                )
        if ok and np.all(np.isfinite(y)):
            cost = float(0.5 * y @ (P @ y) + q @ y + c)
            return HorizonSolution(
                N,
                True,
                max(cost, 0.0),
                y[:nz].reshape(N + 1, n),
                y[nz : nz + nv].reshape(N, m),
                "optimal",
                dt,
            )
        label = "infeasible" if st == clarabel.SolverStatus.PrimalInfeasible else f"solver-error ({st})"
        return HorizonSolution(N, False, float("inf"), None, None, label, dt)


def _with_offset(Qe, x, P, q, Aeq, beq, G) -> tuple:
    """The tube-offset term ||x - z_0||_Qe^2 as n extra variables e with z_0 + e = x and cost e'Qe e.

    Written on e rather than expanded (z_0'Qe z_0 - 2 x'Qe z_0 + x'Qe x) so that the objective Clarabel
    sees keeps the magnitude of J: the expanded form adds a linear term of size |Qe x| and a constant
    x'Qe x that cancel at the optimum, and Clarabel's relative gap tolerance would then stop ~|x'Qe x| *
    CLARABEL_TOL from the optimum (measured: 5e-6 in v_0 with Qe = 1000 Q on the z tube).
    """
    n = Qe.shape[0]
    dim = P.shape[0]
    P = sp.block_diag([P, 2 * sp.csc_matrix(Qe)], format="csc")
    q = np.concatenate([q, np.zeros(n)])
    link = sp.hstack([sp.eye(n, dim), sp.eye(n)])  # z_0 + e = x
    Aeq = sp.vstack([sp.hstack([Aeq, sp.csr_matrix((Aeq.shape[0], n))]), link])
    G = sp.hstack([G, sp.csr_matrix((G.shape[0], n))])
    return P, q, Aeq, np.concatenate([beq, x]), G


def _kkt_ok(P, q, A, b, n_eq: int, y, z) -> bool:
    """KKT conditions of min 1/2 y'Py + q'y s.t. A y + s = b, s in {0}^n_eq x R+^..., at ``ALMOST_TOL``."""
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
        return False
    scale = 1.0 + max(float(np.max(np.abs(b), initial=0.0)), float(np.max(np.abs(q), initial=0.0)))
    res = A @ y - b
    primal = max(float(np.max(np.abs(res[:n_eq]), initial=0.0)), float(np.max(res[n_eq:], initial=0.0)))
    stationarity = float(np.max(np.abs(P @ y + q + A.T @ z), initial=0.0))
    dual_sign = float(np.max(-z[n_eq:], initial=0.0))
    gap = abs(float(z[n_eq:] @ np.maximum(-res[n_eq:], 0.0)))
    return max(primal, stationarity, dual_sign, gap) <= ALMOST_TOL * scale
