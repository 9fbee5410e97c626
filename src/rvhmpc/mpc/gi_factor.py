"""Goldfarb-Idnani factorisation updates of the compiled per-horizon QP kernel (:mod:`rvhmpc.mpc.qp_kernel`).

The state of a horizon is an active set W of linearly independent one-sided rows with the factorisation
J'N_W = [R; 0], J = Z L^{-T} (Z: null-space basis of the terminal map C_N, L L' = Z'H_N Z), so that
N_W'P_N N_W = R'R. Adding a row is one Householder reflection of the trailing rows of J'; dropping one
restores R triangular by Givens rotations applied to R and J' (Goldfarb & Idnani, Math. Prog. 27, 1983).
All functions work in place on the arrays of one horizon index ``h``.
"""

from __future__ import annotations

import numpy as np

from rvhmpc.mpc.numba_jit import BOOL, F1, F2, F3, FLOAT, I1, I2, INT, kernel
from rvhmpc.mpc.tolerances import TOL_DEP, TOL_DROP

__all__ = [
    "add_factor",
    "bound",
    "cold",
    "drop_factor",
    "kkt_point",
    "multipliers",
    "refactor",
    "row_dot",
    "transform",
]


@kernel(F2, I1, I1, INT, F1)
def row_dot(Mv, rs, re, k, v):
    """a_k' v over the support of value row k."""
    s = 0.0
    for col in range(rs[k], re[k]):
        s += Mv[k, col] * v[col]
    return s


@kernel(INT, INT, F1, F1, F1, INT, INT)
def bound(c, k, lo, hi, tb, toff, p):
    """(sign, b) of one-sided row id c on value row k: sign * a_k' y >= b."""
    if c & 1 == 0:
        if toff <= k < toff + p:
            return 1.0, tb[k - toff]
        return 1.0, lo[k]
    return -1.0, -hi[k]


@kernel(F3, F3, INT, INT, F1, INT, INT, F1)
def add_factor(Jt, Rm, h, q, dv, nz, d, w):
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


@kernel(F3, F3, I2, INT, INT, INT, INT, F1)
def drop_factor(Jt, Rm, W, h, q, j, d, mu):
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


@kernel(F3, INT, INT, F2, I1, I1, INT, FLOAT, F1)
def transform(Jt, h, nz, Mv, rs, re, k, sg, dv):
    """dv = J' n for the normal n = sg * a_k."""
    for i in range(nz):
        s = 0.0
        for col in range(rs[k], re[k]):
            s += Jt[h, i, col] * Mv[k, col]
        dv[i] = sg * s


@kernel(F3, INT, INT, F1, F1, F1)
def multipliers(Rm, h, q, e, u, mu):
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


@kernel(F3, F3, I2, I1, I1, F3, INT, INT, INT, F2, I1, I1, I2, F1, F1)
def refactor(Jt, Rm, W, wq, nupd, J0t, h, nz, d, Mv, rs, re, crow, dv, g):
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
        transform(Jt, h, nz, Mv, rs, re, k, sg, dv)
        if add_factor(Jt, Rm, h, q, dv, nz, d, g):
            W[h, q] = c
            q += 1
    wq[h] = q
    nupd[h] = 0


@kernel(F3, F3, I1, I1, F3, INT, INT, INT)
def cold(Jt, Rm, wq, nupd, J0t, h, nz, d):
    for i in range(nz):
        for col in range(d):
            Jt[h, i, col] = J0t[h, i, col]
    wq[h] = 0
    nupd[h] = 0


@kernel(
    INT, INT, INT, INT, I2, F1, F3, F2, I1, I1, I2, F1, F1, F1, INT, INT, F3, F1, F1, F1, F1, F1, BOOL, F3, I1
)
def kkt_point(
    h, q, d, n, W, y0, P, Mv, rs, re, crow, lo, hi, tb, toff, p, Rm, e, u, mu, g, y, drop_ok, Jt, nupd
):
    """Multipliers of W at y0 (dropping negative ones if ``drop_ok``), then y = y0 + P N_W mu.

    Returns the new q.
    """
    while True:
        for jj in range(q):
            c = W[h, jj]
            k = crow[h, c >> 1]
            sg, b = bound(c, k, lo, hi, tb, toff, p)
            e[jj] = b - sg * row_dot(Mv, rs, re, k, y0)
        multipliers(Rm, h, q, e, u, mu)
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
        drop_factor(Jt, Rm, W, h, q, jmin, d, mu)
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


@kernel(F3, F3, I2, I1, I1, F3, INT, INT, INT, INT, INT, INT, INT, I2, I1, F2, I1, I1, F1, F1)
def seed(Jt, Rm, W, wq, nupd, J0t, h, src, shift, n, m, voff, toff, crow, ncr, Mv, rs, re, dv, g):
    """Warm start of horizon index h from the active set of horizon ``src`` (reuse across horizons).

    ``shift`` = 1: ``src`` = h + 1 solved at the previous step (time shift: its stage-j rows become stage
    j - 1, its stage-0 rows are dropped); ``shift`` = 0: ``src`` = h -+ 1 solved at this step. Rows that do
    not exist in horizon h are dropped, tube rows are kept; then a fresh factorisation (dependent rows are
    dropped). Only the speed of the dual method depends on it: the result is verified as always.
    """
    N = h + 1
    q = 0
    for jj in range(wq[src]):
        c = W[src, jj]
        k = crow[src, c >> 1]
        if k < voff:  # z_j row: stage j = k // n
            kk = k - shift * n
            if kk < 0 or kk >= N * n:
                continue
        elif k < toff:  # v_i row
            kk = k - shift * m
            if kk < voff or kk >= voff + N * m:
                continue
        else:  # tube row
            kk = k
        for i in range(ncr[h]):
            if crow[h, i] == kk:
                W[h, q] = 2 * i + (c & 1)
                q += 1
                break
    wq[h] = q
    refactor(Jt, Rm, W, wq, nupd, J0t, h, N * m, n + N * m, Mv, rs, re, crow, dv, g)
