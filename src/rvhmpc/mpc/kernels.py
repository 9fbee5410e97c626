"""Compiled (numba) kernel of the fast exact per-horizon solver: a Goldfarb-Idnani dual active-set method.

One call of :func:`solve_axis` solves the condensed per-horizon QP (eq. 6-7 with the dynamics eliminated,
see :mod:`rvhmpc.mpc.condensed`) of every requested horizon of one axis:

    min 1/2 y'H_N y + f_N(r)'y   s.t.   C_N y = r_N  (eq. 7f),   n_c'y >= b_c  (c in the horizon's rows),

where the one-sided rows c are the finite lower (n_c = a_k, b_c = lo_k) and upper (n_c = -a_k,
b_c = -hi_k) bounds of the value-vector rows a_k of the horizon (z_j, j < N, in X - E; v_j in U - KE;
E_H z_0 >= E_H x - E_h, eq. 7b).

**Terminal equality.** It is eliminated exactly by the null-space basis Z of C_N (computed offline):
with the reduced Hessian Z'H_N Z = L L', the Goldfarb-Idnani factor is J = Z L^{-T} (d_N x (d_N - n)), so
J J' = P_N, the projected inverse Hessian, and the equality-constrained optimum y0_N = G_N r_flat plays the
role of the unconstrained minimiser. Every iterate satisfies C_N y = r_N to rounding.

**Dual active set (Goldfarb & Idnani, Math. Prog. 27, 1983).** The state of a horizon is an active set W
of linearly independent rows with the factorisation J'N_W = [R; 0] (J kept orthogonally updated by Givens
rotations), so N_W'P N_W = R'R. From an S-pair (y optimal subject to the rows of W as equalities, mu >= 0)
the most violated row p is added by the usual primal/dual step; a row of W whose multiplier would turn
negative is dropped (partial step). If the primal step direction vanishes (n_p in the span of the active
normals and of C_N) and no multiplier limits the dual step, the problem is infeasible -- the dual method's
own criterion. The factorisation depends only on W (not on x, r), so it is **kept across calls** as the
warm start: the next call recomputes mu_W at the new data, drops rows with negative multipliers and
continues from there.

**Exactness.** Nothing is accepted on the dual iteration's word:

* *optimal* -- from the final W and mu = (R'R)^{-1}(b_W - N_W'y0) the plan is rebuilt as
  y = y0 + P_N N_W mu (exactly stationary: H y + f = N_W mu + C'nu), then primal feasibility of every row
  (``TOL_PRIMAL``), activity of W and the sign of mu (``TOL_DUAL``) are checked -- the KKT conditions
  of the convex QP, the same test as the numpy verification in :mod:`rvhmpc.mpc.fast`;
* *infeasible* -- the dual ray of the criterion is turned into a Farkas certificate: with r <= 0 the
  multipliers of n_p = N_W r + C'nu + rho, every feasible y satisfies
  n_p'y <= r'b_W + nu'r_N + |rho|'ybound < b_p, where |y| <= ybound on the feasible set
  (|z_0| <= |x| + ebox by the tube, |v| <= vmax by the input box). The verdict is returned only if the
  margin exceeds ``TOL_CERT * (1 + scale)``;
* anything else (iteration limit, failed verification, inconclusive certificate) is retried once from a
  cold start and then handed back as ``ST_FALLBACK`` (the caller solves that horizon by DAQP).

Costs sum ||z_j - r_j||_Q^2 + ||v_j||_R^2 are evaluated from the plan. All kernels use
``@njit(cache=True)``: compiled on first call, cached on disk.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from rvhmpc.mpc.condensed import CondensedAxis

__all__ = [
    "KernelData", "KernelState", "build_kernel_data", "new_state", "solve_axis", "plan_from_y",
    "ST_FALLBACK", "ST_UNCONSTRAINED", "ST_OPTIMAL", "ST_INFEASIBLE", "COUNT_NAMES",
]

logger = logging.getLogger(__name__)

#: Absolute primal tolerance of the final KKT verification (same meaning as in :mod:`rvhmpc.mpc.fast`).
TOL_PRIMAL = 1e-9
#: Multiplier sign tolerance of the final verification, relative to 1 + max |mu|.
TOL_DUAL = 1e-9
#: Farkas margin needed to declare infeasibility, relative to 1 + scale.
TOL_CERT = 1e-9
#: A row is added by the dual iteration when violated by more than this (tighter than TOL_PRIMAL so
#: the rebuilt plan passes the verification).
TOL_ADD = 1e-11
#: The step direction counts as zero (n_p dependent on the active normals) when ||d2|| <= TOL_DEP ||d||.
TOL_DEP = 1e-10
#: Dual step ratio test: only components r_j > TOL_RATIO (1 + max |r|) limit the dual step.
TOL_RATIO = 1e-13
#: Warm start: multipliers below -TOL_DROP (1 + max |mu|) are dropped before the dual iteration.
TOL_DROP = 1e-13
#: Refactorise J, R from scratch after this many rank-one (add/drop) updates of a horizon.
REFACTOR_EVERY = 400
#: Iteration limit of the dual method per horizon: ITER_FACTOR * (rows + d) + ITER_MIN.
ITER_FACTOR = 4
ITER_MIN = 20

#: Status codes (shared with :mod:`rvhmpc.mpc.fast`: 0 = pending/fallback to DAQP).
ST_FALLBACK, ST_UNCONSTRAINED, ST_OPTIMAL, ST_INFEASIBLE = 0, 1, 2, 4
#: Names of the counters of :class:`KernelState` ``counts``.
COUNT_NAMES = (
    "verified", "dual-active-set", "dual-infeasible", "certificate", "kernel-fallback", "kernel-cold-retry",
    "kernel-iter-limit", "kernel-verify-failed", "kernel-cert-inconclusive",
)
_C_VERIFIED, _C_DUAL, _C_DINF, _C_CERT, _C_FALLBACK, _C_COLD, _C_ITER, _C_VERFAIL, _C_CERTFAIL = range(9)
#: LLVM fast-math flags of the kernels: reassociation (vectorised dot products) and FMA contraction only;
#: no finite-math assumptions (the bounds use +-inf).
FASTMATH = {"reassoc", "contract"}
_jit = njit(cache=True, fastmath=FASTMATH)


# ------------------------------------------------------------------------------------------ offline data
@dataclass(frozen=True)
class KernelData:
    """Static arrays of one axis for :func:`solve_axis` (built once by :func:`build_kernel_data`).

    Attributes
    ----------
    G : (N_max, D, (N_max+1) n)   equality-constrained optimum maps, y0_N = G[N-1] r_flat.
    P : (N_max, D, D)             projected inverse Hessians.
    J0t : (N_max, N_max m, D)     transposed Goldfarb-Idnani factors J = Z L^{-T} of the empty active set.
    Cp : (N_max, D, n)            pseudo-inverses of the terminal maps C_N (certificates).
    Mv : (L1, D)                  value-vector map; rows_s, rows_e: (L1,) column support of each row.
    crow : (N_max, Cr)            value rows with a finite bound, per horizon; ncr: (N_max,) their count.
    lo, hi : (L1,)                common bounds (tube lower bounds replaced online by E_H x - E_h).
    EH, Eh : (p, n), (p,)         tube.
    Q, R : (n, n), (m, m)         weights.
    ebox : (n,)                   max |e_i| over E (inf if unbounded).
    vmax : (N_max m,)             max |v| allowed by the input box (inf if unbounded).
    A, B : (n, n), (n, m)         dynamics (plans are rebuilt by z_{j+1} = A z_j + B v_j).
    toff : int                    offset of the tube rows in the value vector.
    """

    G: NDArray[np.float64]
    P: NDArray[np.float64]
    J0t: NDArray[np.float64]
    Cp: NDArray[np.float64]
    Mv: NDArray[np.float64]
    rows_s: NDArray[np.int64]
    rows_e: NDArray[np.int64]
    crow: NDArray[np.int64]
    ncr: NDArray[np.int64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    EH: NDArray[np.float64]
    Eh: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    ebox: NDArray[np.float64]
    vmax: NDArray[np.float64]
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    toff: int

    def args(self) -> tuple:
        """Positional arguments of :func:`solve_axis` after (hs, x, rf)."""
        return (self.G, self.P, self.J0t, self.Cp, self.Mv, self.rows_s, self.rows_e, self.crow, self.ncr,
                self.lo, self.hi, self.EH, self.Eh, self.Q, self.R, self.ebox, self.vmax, self.A, self.B,
                self.toff)

    def nbytes(self, shared: tuple = ()) -> int:
        """Bytes of the arrays, not counting those in ``shared`` (e.g. the condensed axis' own arrays)."""
        return int(sum(
            a.nbytes for a in self.args() if isinstance(a, np.ndarray) and not any(a is b for b in shared)
        ))


@dataclass
class KernelState:
    """Warm-start state of one axis (mutated in place by :func:`solve_axis`).

    Attributes
    ----------
    Jt : (N_max, N_max m, D)   current factor J' of every horizon.
    Rm : (N_max, N_max m, N_max m)   upper-triangular R of every horizon (leading q x q block).
    W : (N_max, N_max m)       active rows as ids 2 i + side (i: index into ``crow[h]``; side 1 = upper).
    wq : (N_max,)              active-set sizes q.
    nupd : (N_max,)            add/drop updates since the last fresh factorisation.
    cok : (N_max,)             horizon has a stored Farkas certificate of infeasibility.
    cw : (N_max, 1 + p + 2 n)  its margin as weights on [1, E_H x - E_h, r_N, |x|].
    cabs : (N_max,)            sum of the magnitudes of its constant terms (rounding scale).
    counts : (len(COUNT_NAMES),)   cumulative path counters.
    iters : (1,)               cumulative dual iterations.
    """

    Jt: NDArray[np.float64]
    Rm: NDArray[np.float64]
    W: NDArray[np.int64]
    wq: NDArray[np.int64]
    nupd: NDArray[np.int64]
    cok: NDArray[np.bool_]
    cw: NDArray[np.float64]
    cabs: NDArray[np.float64]
    counts: NDArray[np.int64]
    iters: NDArray[np.int64]

    def args(self) -> tuple:
        return (self.Jt, self.Rm, self.W, self.wq, self.nupd, self.cok, self.cw, self.cabs, self.counts,
                self.iters)

    def reset(self, data: KernelData) -> None:
        """Cold start for every horizon (empty active sets)."""
        self.Jt[:] = data.J0t
        self.Rm[:] = 0.0
        self.W[:] = 0
        self.wq[:] = 0
        self.nupd[:] = 0
        self.cok[:] = False

    def nbytes(self) -> int:
        return int(sum(a.nbytes for a in self.args()))


def build_kernel_data(
    c: CondensedAxis,
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    EH: NDArray[np.float64],
    Eh: NDArray[np.float64],
    Q: NDArray[np.float64],
    R: NDArray[np.float64],
    ebox: NDArray[np.float64],
    vmax: NDArray[np.float64],
) -> KernelData:
    """Offline data of :func:`solve_axis` from the condensed axis (O(N_max^4) flops, a few ms).

    Parameters
    ----------
    c : CondensedAxis
    A, B : dynamics of the axis.
    EH, Eh : tube E = {e : EH e <= Eh}.
    Q, R : stage weights of eq. (6).
    ebox : (n,) ndarray
        max |e_i| over E (inf if E is unbounded: infeasibility then falls back to DAQP).
    vmax : (N_max m,) ndarray
        max(|v_lo|, |v_hi|) per input entry (inf if unbounded).
    """
    n, m, Nm, D, L1 = c.n, c.m, c.N_max, c.D, c.L1
    nr = (Nm + 1) * n
    nzm = Nm * m
    J0t = np.zeros((Nm, nzm, D))
    Cp = np.zeros((Nm, D, n))
    for N in range(1, Nm + 1):
        d = n + N * m
        C = c.Phi[N][:, :d]
        U, s, Vt = np.linalg.svd(C)
        Z = Vt[n:].T  # orthonormal basis of null(C_N); condense() already checked the rank
        Hn = c.H[N - 1, :d, :d]
        L = np.linalg.cholesky(Z.T @ Hn @ Z)
        J = np.linalg.solve(L, Z.T).T  # Z L^{-T}
        J0t[N - 1, : N * m, :d] = J.T
        Cp[N - 1, :d, :] = Vt[:n].T @ np.diag(1.0 / s) @ U.T
    rows_s = np.zeros(L1, dtype=np.int64)
    rows_e = np.zeros(L1, dtype=np.int64)
    for k in range(nr):
        rows_e[k] = min(n + (k // n) * m, D)
    for i in range(Nm * m):
        rows_s[c.voff + i] = n + i
        rows_e[c.voff + i] = n + i + 1
    rows_e[c.toff : c.dummy] = n
    lo = np.array(c.lo_common)
    hi = np.array(c.hi_common)
    lo[c.toff : c.dummy] = 0.0  # placeholder: E_H x - E_h online
    hi[c.toff : c.dummy] = np.inf
    lists = []
    for N in range(1, Nm + 1):
        cand = list(range(N * n)) + [c.voff + i for i in range(N * m)] + list(range(c.toff, c.dummy))
        lists.append([k for k in cand if c.toff <= k < c.dummy or np.isfinite(lo[k]) or np.isfinite(hi[k])])
    Cr = max(len(rl) for rl in lists)
    crow = np.zeros((Nm, Cr), dtype=np.int64)
    ncr = np.zeros(Nm, dtype=np.int64)
    for h, rl in enumerate(lists):
        crow[h, : len(rl)] = rl
        ncr[h] = len(rl)
    return KernelData(
        G=np.ascontiguousarray(c.G), P=np.ascontiguousarray(c.P), J0t=J0t, Cp=Cp,
        Mv=np.ascontiguousarray(c.Mv), rows_s=rows_s, rows_e=rows_e, crow=crow, ncr=ncr, lo=lo, hi=hi,
        EH=np.ascontiguousarray(EH, dtype=float), Eh=np.ascontiguousarray(Eh, dtype=float).reshape(-1),
        Q=np.ascontiguousarray(Q, dtype=float), R=np.ascontiguousarray(R, dtype=float),
        ebox=np.ascontiguousarray(ebox, dtype=float), vmax=np.ascontiguousarray(vmax, dtype=float),
        A=np.ascontiguousarray(A, dtype=float), B=np.ascontiguousarray(B, dtype=float), toff=int(c.toff),
    )


def new_state(data: KernelData) -> KernelState:
    """Cold warm-start state for ``data``."""
    Nm, nzm, D = data.J0t.shape
    nw = 1 + data.Eh.shape[0] + 2 * data.Q.shape[0]
    return KernelState(
        Jt=data.J0t.copy(), Rm=np.zeros((Nm, nzm, nzm)), W=np.zeros((Nm, nzm), dtype=np.int64),
        wq=np.zeros(Nm, dtype=np.int64), nupd=np.zeros(Nm, dtype=np.int64),
        cok=np.zeros(Nm, dtype=np.bool_), cw=np.zeros((Nm, nw)), cabs=np.zeros(Nm),
        counts=np.zeros(len(COUNT_NAMES), dtype=np.int64), iters=np.zeros(1, dtype=np.int64),
    )


# ------------------------------------------------------------------------------------------ kernels
@_jit
def _row_dot(Mv, rs, re, k, v):
    """a_k' v over the support of value row k."""
    s = 0.0
    for col in range(rs[k], re[k]):
        s += Mv[k, col] * v[col]
    return s


@_jit
def _values(y, N, n, m, voff, toff, A, B, EH, out):
    """Value-vector entries of horizon N at the plan (or direction) y: z_j (j < N) by the dynamics
    recursion z_{j+1} = A z_j + B v_j, v_j, and E_H z_0 -- the rows a_k'y of the module docstring."""
    for a in range(n):
        out[a] = y[a]
    for j in range(N - 1):
        for a in range(n):
            s = 0.0
            for b in range(n):
                s += A[a, b] * out[j * n + b]
            for b in range(m):
                s += B[a, b] * y[n + j * m + b]
            out[(j + 1) * n + a] = s
    for i in range(N * m):
        out[voff + i] = y[n + i]
    for k in range(EH.shape[0]):
        s = 0.0
        for a in range(n):
            s += EH[k, a] * y[a]
        out[toff + k] = s


@_jit
def _bound(c, k, lo, hi, tb, toff, p):
    """(sign, b) of one-sided row id c on value row k: sign * a_k' y >= b."""
    if c & 1 == 0:
        if toff <= k < toff + p:
            return 1.0, tb[k - toff]
        return 1.0, lo[k]
    return -1.0, -hi[k]


@_jit
def _add_factor(Jt, Rm, h, q, dv, nz, d, w):
    """Append a row with transformed normal dv = J'n to the factorisation.

    One Householder reflection of rows q..nz-1 of J' maps dv[q:] to (alpha, 0, ..., 0); R gains the column
    dv[:q+1]. Returns False (changing nothing) if the row is linearly dependent on the active rows
    (||dv[q:]|| <= TOL_DEP ||dv||). ``w``: (D,) workspace.
    """
    dn = 0.0
    for k in range(nz):
        dn += dv[k] * dv[k]
    d2 = 0.0
    for k in range(q, nz):
        d2 += dv[k] * dv[k]
    if q >= nz or d2 <= (TOL_DEP * TOL_DEP) * dn:
        return False
    if q + 1 < nz:
        nrm = np.sqrt(d2)
        alpha = -nrm if dv[q] >= 0.0 else nrm
        dv[q] -= alpha  # u = dv[q:] - alpha e_1, u'u = 2 (d2 - alpha dv[q]_old)
        uu = 0.0
        for k in range(q, nz):
            uu += dv[k] * dv[k]
        beta = 2.0 / uu
        for col in range(d):
            w[col] = 0.0
        for k in range(q, nz):
            uk = dv[k]
            for col in range(d):
                w[col] += uk * Jt[h, k, col]
        for k in range(q, nz):
            bk = beta * dv[k]
            for col in range(d):
                Jt[h, k, col] -= bk * w[col]
        dv[q] = alpha
        for k in range(q + 1, nz):
            dv[k] = 0.0
    for i in range(q + 1):
        Rm[h, i, q] = dv[i]
    return True


@_jit
def _drop_factor(Jt, Rm, W, h, q, j, d, mu):
    """Remove active row j (of q) from W, mu and the factorisation (Givens restoring R triangular)."""
    for col in range(j, q - 1):
        for i in range(q):
            Rm[h, i, col] = Rm[h, i, col + 1]
        W[h, col] = W[h, col + 1]
        mu[col] = mu[col + 1]
    for i in range(q):
        Rm[h, i, q - 1] = 0.0
    for col in range(j, q - 1):
        a = Rm[h, col, col]
        b = Rm[h, col + 1, col]
        if b == 0.0:
            continue
        hyp = np.sqrt(a * a + b * b)
        cs = a / hyp
        sn = b / hyp
        for l2 in range(col, q - 1):
            ra = Rm[h, col, l2]
            rb = Rm[h, col + 1, l2]
            Rm[h, col, l2] = cs * ra + sn * rb
            Rm[h, col + 1, l2] = -sn * ra + cs * rb
        Rm[h, col + 1, col] = 0.0
        for c2 in range(d):
            ja = Jt[h, col, c2]
            jb = Jt[h, col + 1, c2]
            Jt[h, col, c2] = cs * ja + sn * jb
            Jt[h, col + 1, c2] = -sn * ja + cs * jb


@_jit
def _transform(Jt, h, nz, Mv, rs, re, k, sg, dv):
    """dv = J' n for the normal n = sg * a_k."""
    for i in range(nz):
        s = 0.0
        for col in range(rs[k], re[k]):
            s += Jt[h, i, col] * Mv[k, col]
        dv[i] = sg * s


@_jit
def _multipliers(Rm, h, q, e, u, mu):
    """mu = (R'R)^{-1} e by two triangular solves (u = R^{-T} e)."""
    for j in range(q):
        s = e[j]
        for i in range(j):
            s -= Rm[h, i, j] * u[i]
        u[j] = s / Rm[h, j, j]
    for j in range(q - 1, -1, -1):
        s = u[j]
        for l2 in range(j + 1, q):
            s -= Rm[h, j, l2] * mu[l2]
        mu[j] = s / Rm[h, j, j]


@_jit
def _refactor(Jt, Rm, W, wq, nupd, J0t, h, nz, d, Mv, rs, re, crow, dv, g):
    """Fresh factorisation of the current active set (rows found dependent are dropped)."""
    q_old = wq[h]
    for i in range(nz):
        for col in range(d):
            Jt[h, i, col] = J0t[h, i, col]
    q = 0
    for jj in range(q_old):
        c = W[h, jj]
        k = crow[h, c >> 1]
        sg = 1.0 if c & 1 == 0 else -1.0
        _transform(Jt, h, nz, Mv, rs, re, k, sg, dv)
        if _add_factor(Jt, Rm, h, q, dv, nz, d, g):
            W[h, q] = c
            q += 1
    wq[h] = q
    nupd[h] = 0


@_jit
def _cold(Jt, Rm, wq, nupd, J0t, h, nz, d):
    for i in range(nz):
        for col in range(d):
            Jt[h, i, col] = J0t[h, i, col]
    wq[h] = 0
    nupd[h] = 0


@_jit
def _kkt_point(h, q, d, n, W, y0, P, Mv, rs, re, crow, lo, hi, tb, toff, p, Rm, e, u, mu, g, y, drop_ok,
               Jt, nupd):
    """Multipliers of W at y0 (dropping negative ones if ``drop_ok``), then y = y0 + P N_W mu.

    Returns the new q.
    """
    while True:
        for jj in range(q):
            c = W[h, jj]
            k = crow[h, c >> 1]
            sg, b = _bound(c, k, lo, hi, tb, toff, p)
            e[jj] = b - sg * _row_dot(Mv, rs, re, k, y0)
        _multipliers(Rm, h, q, e, u, mu)
        if not drop_ok or q == 0:
            break
        jmin = -1
        mmin = 0.0
        mabs = 0.0
        for jj in range(q):
            mabs = max(mabs, abs(mu[jj]))
            if mu[jj] < mmin:
                mmin = mu[jj]
                jmin = jj
        if jmin < 0 or mmin >= -TOL_DROP * (1.0 + mabs):
            break
        _drop_factor(Jt, Rm, W, h, q, jmin, d, mu)
        nupd[h] += 1
        q -= 1
    for a in range(d):
        g[a] = 0.0
    for jj in range(q):
        c = W[h, jj]
        k = crow[h, c >> 1]
        sg = 1.0 if c & 1 == 0 else -1.0
        w = sg * mu[jj]
        for col in range(rs[k], re[k]):
            g[col] += w * Mv[k, col]
    for a in range(d):
        s = y0[a]
        for b2 in range(d):
            s += P[h, a, b2] * g[b2]
        y[a] = s
    return q


@_jit
def _cert_eval(h, cw, cabs, tb, rf, N, x):
    """(margin, scale) of the stored certificate of horizon index h at (x, r)."""
    n = x.shape[0]
    p = tb.shape[0]
    margin = cw[h, 0]
    scale = cabs[h]
    for k in range(p):
        t = cw[h, 1 + k] * tb[k]
        margin += t
        scale += abs(t)
    for a in range(n):
        t = cw[h, 1 + p + a] * rf[N * n + a]
        margin += t
        scale += abs(t)
        t = cw[h, 1 + p + n + a] * abs(x[a])
        margin += t
        scale += abs(t)
    return margin, scale


@_jit
def _certificate(h, q, d, n, N, W, r, pc, pk, Mv, rs, re, crow, lo, hi, tb, toff, p, Cp, rf, x, ebox,
                 vmax, g, cok, cw, cabs):
    """Farkas certificate from the dual ray (r, row pc); stored and True iff it proves infeasibility.

    With r~ = min(r, 0) and g = n_p - N_W r~ = C'nu + rho (nu = C^+' g), every feasible y satisfies
    n_p'y <= r~'b_W + nu'r_N + |rho|'ybound, so b_p - r~'b_W - nu'r_N - |rho|'ybound > 0 proves that
    n_p'y >= b_p cannot hold. The margin is affine in (E_H x - E_h, r_N, |x|) and is stored as weights, so
    a later call re-checks it in O(p + n) (see :func:`_cert_eval`).
    """
    cok[h] = False
    for a in range(cw.shape[1]):
        cw[h, a] = 0.0
    c0 = 0.0
    ca = 0.0
    sgp, bp = _bound(pc, pk, lo, hi, tb, toff, p)
    if toff <= pk < toff + p:
        cw[h, 1 + pk - toff] += 1.0
    else:
        c0 += bp
        ca += abs(bp)
    for a in range(d):
        g[a] = 0.0
    for col in range(rs[pk], re[pk]):
        g[col] += sgp * Mv[pk, col]
    for jj in range(q):
        rj = min(r[jj], 0.0)
        if rj == 0.0:
            continue
        c = W[h, jj]
        k = crow[h, c >> 1]
        sg, b = _bound(c, k, lo, hi, tb, toff, p)
        if toff <= k < toff + p:
            cw[h, 1 + k - toff] -= rj
        else:
            c0 -= rj * b
            ca += abs(rj * b)
        for col in range(rs[k], re[k]):
            g[col] -= rj * sg * Mv[k, col]
    # nu = Cp' g, rho = g - C' nu (C rows: the z_N rows of the value vector)
    for a in range(n):
        nu = 0.0
        for b2 in range(d):
            nu += Cp[h, b2, a] * g[b2]
        cw[h, 1 + p + a] = -nu
        kr = N * n + a
        for col in range(rs[kr], re[kr]):
            g[col] -= nu * Mv[kr, col]
    for a in range(d):
        ra = abs(g[a])
        if ra == 0.0:
            continue
        yb = ebox[a] if a < n else vmax[a - n]
        if not np.isfinite(yb):
            return False
        if a < n:
            cw[h, 1 + p + n + a] = -ra
        c0 -= ra * yb
        ca += ra * yb
    cw[h, 0] = c0
    cabs[h] = ca
    margin, scale = _cert_eval(h, cw, cabs, tb, rf, N, x)
    ok = margin > TOL_CERT * (1.0 + scale)
    cok[h] = ok
    return ok


@_jit
def _plan(n, m, N, y, A, B, rf, Q, R, Z, U, i_out):
    """z_0 = y[:n], z_{j+1} = A z_j + B v_j (j < N), v into Z[i_out], U[i_out]; returns the cost of eq. (6)
    without gamma N, sum_{j<=N} ||z_j - r_j||_Q^2 + sum_{j<N} ||v_j||_R^2."""
    for a in range(n):
        Z[i_out, 0, a] = y[a]
    for j in range(N):
        for a in range(m):
            U[i_out, j, a] = y[n + j * m + a]
        for a in range(n):
            s = 0.0
            for b in range(n):
                s += A[a, b] * Z[i_out, j, b]
            for b in range(m):
                s += B[a, b] * y[n + j * m + b]
            Z[i_out, j + 1, a] = s
    J = 0.0
    for j in range(N + 1):
        for a in range(n):
            s = 0.0
            for b in range(n):
                s += Q[a, b] * (Z[i_out, j, b] - rf[j * n + b])
            J += (Z[i_out, j, a] - rf[j * n + a]) * s
    for j in range(N):
        for a in range(m):
            s = 0.0
            for b in range(m):
                s += R[a, b] * y[n + j * m + b]
            J += y[n + j * m + a] * s
    return J


@_jit
def plan_from_y(y, N, A, B, rf, Q, R, Z, U, i_out):
    """Fill Z[i_out], U[i_out] from a plan y of horizon N (used for DAQP fallbacks); returns the cost."""
    return _plan(Q.shape[0], R.shape[0], N, y, A, B, rf, Q, R, Z, U, i_out)


@_jit
def _solve_horizon(h, x, rf, tb, G, P, J0t, Cp, Mv, rs, re, crow, ncr, lo, hi, Q, R, ebox, vmax, A, B, EH,
                   toff, Jt, Rm, W, wq, nupd, cok, cw, cabs, counts, iters, y0, y, V, dV, zdir, dv, r, mu, e,
                   u, g, inw, warm):
    """Solve horizon index h; returns a status code (plan in ``y``)."""
    n = x.shape[0]
    m = R.shape[0]
    p = tb.shape[0]
    N = h + 1
    voff = (G.shape[0] + 1) * n
    if cok[h]:
        margin, scale = _cert_eval(h, cw, cabs, tb, rf, N, x)
        if margin > TOL_CERT * (1.0 + scale):
            counts[_C_CERT] += 1
            return ST_INFEASIBLE
        cok[h] = False
    d = n + N * m
    nz = N * m
    nrow = ncr[h]
    nrN = (N + 1) * n
    for a in range(d):
        s = 0.0
        for b2 in range(nrN):
            s += G[h, a, b2] * rf[b2]
        y0[a] = s
    if not warm:
        _cold(Jt, Rm, wq, nupd, J0t, h, nz, d)
    elif nupd[h] > REFACTOR_EVERY:
        _refactor(Jt, Rm, W, wq, nupd, J0t, h, nz, d, Mv, rs, re, crow, dv, g)
    q = wq[h]
    maxit = ITER_FACTOR * (2 * nrow + d) + ITER_MIN
    it = 0
    gi_steps = 0
    used_gi = False
    for _pass in range(3):
        q = _kkt_point(h, q, d, n, W, y0, P, Mv, rs, re, crow, lo, hi, tb, toff, p, Rm, e, u, mu, g, y,
                       True, Jt, nupd)
        wq[h] = q
        # --- KKT verification of (W, mu, y)
        for i in range(2 * nrow):
            inw[i] = False
        for jj in range(q):
            inw[W[h, jj]] = True
        worst = 0.0
        ok = True
        _values(y, N, n, m, voff, toff, A, B, EH, V)
        for i in range(nrow):
            k = crow[h, i]
            vk = V[k]
            if toff <= k < toff + p:
                lk = tb[k - toff]
            else:
                lk = lo[k]
            sl = vk - lk
            if inw[2 * i]:
                if abs(sl) > TOL_PRIMAL:
                    ok = False
            elif sl < worst:
                worst = sl
            su = hi[k] - vk
            if inw[2 * i + 1]:
                if abs(su) > TOL_PRIMAL:
                    ok = False
            elif su < worst:
                worst = su
        mabs = 0.0
        mmin = 0.0
        for jj in range(q):
            mabs = max(mabs, abs(mu[jj]))
            mmin = min(mmin, mu[jj])
        if mmin < -TOL_DUAL * (1.0 + mabs):
            ok = False
        if ok and worst >= -TOL_PRIMAL:
            if not used_gi:
                counts[_C_VERIFIED] += 1
            else:
                counts[_C_DUAL] += 1
            iters[0] += gi_steps
            return ST_UNCONSTRAINED if q == 0 else ST_OPTIMAL
        if not ok:
            counts[_C_VERFAIL] += 1
            break
        # --- dual iteration from the S-pair (y, W, mu >= 0)
        for jj in range(q):
            if mu[jj] < 0.0:
                mu[jj] = 0.0
        infeasible = False
        failed = False
        while True:
            # most violated row not in W
            worst = -TOL_ADD
            pc = -1
            for i in range(nrow):
                k = crow[h, i]
                if not inw[2 * i]:
                    lk = tb[k - toff] if toff <= k < toff + p else lo[k]
                    sl = V[k] - lk
                    if sl < worst:
                        worst = sl
                        pc = 2 * i
                if not inw[2 * i + 1]:
                    su = hi[k] - V[k]
                    if su < worst:
                        worst = su
                        pc = 2 * i + 1
            if pc < 0:
                break
            pk = crow[h, pc >> 1]
            sgp = 1.0 if pc & 1 == 0 else -1.0
            sp = worst
            mup = 0.0
            while True:
                it += 1
                gi_steps += 1
                if it > maxit:
                    counts[_C_ITER] += 1
                    failed = True
                    break
                _transform(Jt, h, nz, Mv, rs, re, pk, sgp, dv)
                dn = 0.0
                d2 = 0.0
                for k2 in range(nz):
                    dn += dv[k2] * dv[k2]
                    if k2 >= q:
                        d2 += dv[k2] * dv[k2]
                # r = R^{-1} d1
                rmax = 0.0
                for j in range(q - 1, -1, -1):
                    s = dv[j]
                    for l2 in range(j + 1, q):
                        s -= Rm[h, j, l2] * r[l2]
                    r[j] = s / Rm[h, j, j]
                    rmax = max(rmax, abs(r[j]))
                t1 = np.inf
                kd = -1
                for j in range(q):
                    if r[j] > TOL_RATIO * (1.0 + rmax):
                        ratio = mu[j] / r[j]
                        if ratio < t1:
                            t1 = ratio
                            kd = j
                dep = q >= nz or d2 <= (TOL_DEP * TOL_DEP) * dn
                if dep:
                    if kd < 0:
                        infeasible = True
                        break
                    for j in range(q):
                        mu[j] -= t1 * r[j]
                    mup += t1
                    inw[W[h, kd]] = False
                    _drop_factor(Jt, Rm, W, h, q, kd, d, mu)
                    nupd[h] += 1
                    q -= 1
                    continue
                t2 = -sp / d2
                t = min(t1, t2)
                # primal step along z = J2 d2
                for a in range(d):
                    zdir[a] = 0.0
                for k2 in range(q, nz):
                    w = dv[k2]
                    for a in range(d):
                        zdir[a] += w * Jt[h, k2, a]
                for a in range(d):
                    y[a] += t * zdir[a]
                _values(zdir, N, n, m, voff, toff, A, B, EH, dV)
                for i in range(nrow):
                    k = crow[h, i]
                    V[k] += t * dV[k]
                sp += t * d2
                for j in range(q):
                    mu[j] -= t * r[j]
                mup += t
                if t2 <= t1:
                    if not _add_factor(Jt, Rm, h, q, dv, nz, d, g):
                        failed = True
                        break
                    W[h, q] = pc
                    mu[q] = mup
                    inw[pc] = True
                    q += 1
                    nupd[h] += 1
                    break
                inw[W[h, kd]] = False
                _drop_factor(Jt, Rm, W, h, q, kd, d, mu)
                nupd[h] += 1
                q -= 1
            if infeasible or failed:
                break
        wq[h] = q
        iters[0] += gi_steps
        gi_steps = 0
        if infeasible:
            if _certificate(h, q, d, n, N, W, r, pc, pk, Mv, rs, re, crow, lo, hi, tb, toff, p, Cp, rf, x,
                            ebox, vmax, g, cok, cw, cabs):
                counts[_C_DINF] += 1
                return ST_INFEASIBLE
            counts[_C_CERTFAIL] += 1
            break
        if failed:
            break
        used_gi = True
    return ST_FALLBACK


@_jit
def solve_axis(hs, x, rf, G, P, J0t, Cp, Mv, rs, re, crow, ncr, lo, hi, EH, Eh, Q, R, ebox, vmax, A, B,
               toff, Jt, Rm, W, wq, nupd, cok, cw, cabs, counts, iters):
    """Solve every horizon index in ``hs`` (N - 1) of one axis at (x, r) in one call.

    Parameters
    ----------
    hs : (H,) int64
        Horizon indices N - 1, in output order (duplicates allowed).
    x : (n,) float64
        Measured state x(k).
    rf : ((N_max+1) n,) float64
        Flattened reference r(k), ..., r(k + N_max).
    G ... toff
        :meth:`KernelData.args`.
    Jt ... iters
        :meth:`KernelState.args` (updated in place: warm starts and counters).

    Returns
    -------
    status : (H,) int8
        ST_UNCONSTRAINED / ST_OPTIMAL (verified KKT point), ST_INFEASIBLE (Farkas-proven) or
        ST_FALLBACK (not settled; solve by another method).
    cost : (H,) float64
        Cost of eq. (6) without gamma N (inf unless optimal).
    Y : (H, D) float64
        Plans y = [z_0, v_0..v_{N-1}] (zero-padded).
    Z : (H, N_max+1, n), U : (H, N_max, m) float64
        Nominal states z_0..z_N and inputs v_0..v_{N-1} of each optimal plan (leading N+1 / N rows).
    """
    H = hs.shape[0]
    n = x.shape[0]
    m = R.shape[0]
    Nm, _, D = J0t.shape
    nzm = Nm * m
    p = Eh.shape[0]
    tb = np.empty(p)
    for k in range(p):
        s = -Eh[k]
        for a in range(n):
            s += EH[k, a] * x[a]
        tb[k] = s
    status = np.zeros(H, dtype=np.int8)
    cost = np.full(H, np.inf)
    Y = np.zeros((H, D))
    Z = np.zeros((H, Nm + 1, n))
    U = np.zeros((H, Nm, m))
    Cr = crow.shape[1]
    y0 = np.empty(D)
    V = np.empty(Mv.shape[0])
    dV = np.empty(Mv.shape[0])
    zdir = np.empty(D)
    dv = np.empty(nzm)
    r = np.empty(nzm + 1)
    mu = np.empty(nzm + 1)
    e = np.empty(nzm + 1)
    u = np.empty(nzm + 1)
    g = np.empty(D)
    inw = np.zeros(2 * Cr, dtype=np.bool_)
    for ih in range(H):
        h = hs[ih]
        y = Y[ih]
        st = _solve_horizon(h, x, rf, tb, G, P, J0t, Cp, Mv, rs, re, crow, ncr, lo, hi, Q, R, ebox, vmax,
                            A, B, EH, toff, Jt, Rm, W, wq, nupd, cok, cw, cabs, counts, iters, y0, y, V, dV,
                            zdir, dv, r, mu, e, u, g, inw, True)
        if st == ST_FALLBACK:
            counts[_C_COLD] += 1
            st = _solve_horizon(h, x, rf, tb, G, P, J0t, Cp, Mv, rs, re, crow, ncr, lo, hi, Q, R, ebox,
                                vmax, A, B, EH, toff, Jt, Rm, W, wq, nupd, cok, cw, cabs, counts, iters, y0, y,
                                V, dV, zdir, dv, r, mu, e, u, g, inw, False)
        if st == ST_FALLBACK:
            counts[_C_FALLBACK] += 1
            _cold(Jt, Rm, wq, nupd, J0t, h, (h + 1) * m, n + (h + 1) * m)
        status[ih] = st
        if st == ST_OPTIMAL or st == ST_UNCONSTRAINED:
            N = h + 1
            cost[ih] = _plan(n, m, N, y, A, B, rf, Q, R, Z, U, ih)
        else:
            for a in range(D):
                y[a] = 0.0
    return status, cost, Y, Z, U
