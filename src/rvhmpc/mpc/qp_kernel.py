"""Compiled (numba) per-horizon QP kernel of the fast exact layer: a Goldfarb-Idnani dual active-set method.

:func:`solve_horizon` solves the condensed per-horizon QP (eq. 6-7 with the dynamics eliminated, see
:mod:`rvhmpc.mpc.condensed`) of one horizon of one axis:

    min 1/2 y'H_N y + f_N(r^N, x)'y   s.t.   C_N y = r_N  (eq. 7f),   n_c'y >= b_c  (c in the horizon's rows),

where the one-sided rows c are the finite lower (n_c = a_k, b_c = lo_k) and upper (n_c = -a_k,
b_c = -hi_k) bounds of the value-vector rows a_k of the horizon (z_j, j < N, in X - E; v_j in U - KE;
E_H z_0 >= E_H x - E_h, eq. 7b), and r^N is the stage reference of horizon N (the caller's r, or with an
approach slope s, r^N_j = r_j + (N - j) s_j; r^N_N = r_N). H_N and f_N carry the tube-offset term
||x - z_0||_Qe^2 of :mod:`rvhmpc.mpc.types` (2 Qe in H_N, -2 Qe x in f_N; skipped for an axis with Qe = 0).

**Terminal equality.** It is eliminated exactly by the null-space basis Z of C_N (computed offline):
with the reduced Hessian Z'H_N Z = L L', the Goldfarb-Idnani factor is J = Z L^{-T} (d_N x (d_N - n)), so
J J' = P_N, the projected inverse Hessian, and the equality-constrained optimum
y0_N = G_N r^N_flat + Gx_N x (the state part only with the tube-offset term) plays the role of the
unconstrained minimiser. Every iterate satisfies C_N y = r_N to rounding.

**Dual active set (Goldfarb & Idnani, Math. Prog. 27, 1983; factor updates in**
:mod:`rvhmpc.mpc.gi_factor`). From an S-pair (y optimal subject to the rows of W as equalities, mu >= 0)
the most violated row p is added by the usual primal/dual step; a row of W whose multiplier would turn
negative is dropped (partial step). If the primal step direction vanishes (n_p in the span of the active
normals and of C_N) and no multiplier limits the dual step, the problem is infeasible -- the dual
method's own criterion. The factorisation depends only on W (not on x, r), so it is **kept across calls**
as the warm start: the next call recomputes mu_W at the new data, drops rows with negative multipliers and
continues from there.

**Exactness.** Nothing is accepted on the dual iteration's word:

* *optimal* -- from the final W and mu = (R'R)^{-1}(b_W - N_W'y0) the plan is rebuilt as
  y = y0 + P_N N_W mu (exactly stationary: H y + f = N_W mu + C'nu), then primal feasibility of every row
  (``TOL_PRIMAL``), activity of W and the sign of mu (``TOL_DUAL``) are checked -- the KKT conditions
  of the convex QP;
* *infeasible* -- the dual ray of the criterion is turned into a Farkas certificate: with r <= 0 the
  multipliers of n_p = N_W r + C'nu + rho, every feasible y satisfies
  n_p'y <= r'b_W + nu'r_N + |rho|'ybound < b_p, where |y| <= ybound on the feasible set
  (|z_0| <= |x| + ebox by the tube, |v| <= vmax by the input box). The verdict is returned only if the
  margin exceeds ``TOL_CERT * (1 + scale)``. The certificate does not involve the cost, so it holds for
  every approach slope and tube-offset weight;
* anything else (iteration limit, failed verification, inconclusive certificate) is retried once from a
  cold start by the caller and then handed back as ``PENDING`` (solved by DAQP).

Costs sum ||z_j - r^N_j||_Q^2 + ||v_j||_R^2 (+ ||x - z_0||_Qe^2) are evaluated from the plan.
:func:`solve_horizon` is one long function on purpose (a numba kernel): the state of the dual loop lives
in ~40 arrays, and splitting the loop would pass them all on every iteration.
"""

# shape: long because the dual active-set method and its certificate are one algorithm (shared helpers)

from __future__ import annotations

import numpy as np

from rvhmpc.mpc.gi_factor import add_factor, bound, cold, drop_factor, kkt_point, refactor, transform
from rvhmpc.mpc.kernel_data import COUNT_NAMES
from rvhmpc.mpc.numba_jit import B1, BOOL, F1, F2, F3, I1, I2, INT, kernel
from rvhmpc.mpc.status import HorizonStatus
from rvhmpc.mpc.tolerances import (
    ITER_FACTOR,
    ITER_MIN,
    REFACTOR_EVERY,
    TOL_ADD,
    TOL_CERT,
    TOL_DEP,
    TOL_DUAL,
    TOL_PRIMAL,
    TOL_RATIO,
)

__all__ = ["plan_cost", "solve_horizon", "values"]

ST_PENDING = int(HorizonStatus.PENDING)
ST_UNCONSTRAINED = int(HorizonStatus.UNCONSTRAINED)
ST_OPTIMAL = int(HorizonStatus.OPTIMAL)
ST_INFEASIBLE = int(HorizonStatus.INFEASIBLE)
(_C_VERIFIED, _C_DUAL, _C_DINF, _C_CERT, _C_FALLBACK, _C_COLD, _C_ITER, _C_VERFAIL, _C_CERTFAIL) = (
    COUNT_NAMES.index(k)
    for k in (
        "verified",
        "dual-active-set",
        "dual-infeasible",
        "certificate",
        "kernel-fallback",
        "kernel-cold-retry",
        "kernel-iter-limit",
        "kernel-verify-failed",
        "kernel-cert-inconclusive",
    )
)


@kernel(F1, INT, INT, INT, INT, INT, F2, F2, F2, F1)
def values(y, N, n, m, voff, toff, A, B, EH, out):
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


@kernel(INT, F2, F1, F1, F1, INT, F1)
def cert_eval(h, cw, cabs, tb, rf, N, x):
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


@kernel(
    INT,
    INT,
    INT,
    INT,
    INT,
    I2,
    F1,
    INT,
    INT,
    F2,
    I1,
    I1,
    I2,
    F1,
    F1,
    F1,
    INT,
    INT,
    F3,
    F1,
    F1,
    F1,
    F1,
    F1,
    I1,
    F2,
    F1,
)
# shape: long because the KKT certificate's checks share one pass over the active set
def certificate(
    h,
    q,
    d,
    n,
    N,
    W,
    r,
    pc,
    pk,
    Mv,
    rs,
    re,
    crow,
    lo,
    hi,
    tb,
    toff,
    p,
    Cp,
    rf,
    x,
    ebox,
    vmax,
    g,
    cok,
    cw,
    cabs,
):
    """Farkas certificate from the dual ray (r, row pc); stored and True iff it proves infeasibility.

    With r~ = min(r, 0) and g = n_p - N_W r~ = C'nu + rho (nu = C^+' g), every feasible y satisfies
    n_p'y <= r~'b_W + nu'r_N + |rho|'ybound, so b_p - r~'b_W - nu'r_N - |rho|'ybound > 0 proves that
    n_p'y >= b_p cannot hold. The margin is affine in (E_H x - E_h, r_N, |x|) and is stored as weights, so
    a later call re-checks it in O(p + n) (see :func:`cert_eval`).
    """
    cok[h] = False
    for a in range(cw.shape[1]):
        cw[h, a] = 0.0
    c0 = 0.0
    ca = 0.0
    sgp, bp = bound(pc, pk, lo, hi, tb, toff, p)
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
        sg, b = bound(c, k, lo, hi, tb, toff, p)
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
    margin, scale = cert_eval(h, cw, cabs, tb, rf, N, x)
    ok = margin > TOL_CERT * (1.0 + scale)
    cok[h] = ok
    return ok


@kernel(INT, INT, INT, F1, F2, F2, F1, F2, F2, F3, F3, INT, F1, F2, BOOL, F2, INT)
def plan_cost(n, m, N, y, A, B, rf, Q, R, Z, U, i_out, x, Qe, qe, Qt, nt):
    """z_0 = y[:n], z_{j+1} = A z_j + B v_j (j < N), v into Z[i_out], U[i_out]; returns the cost of eq. (6)
    without gamma N, sum_{j<=N} ||z_j - r_j||_Q^2 + sum_{j<N} ||v_j||_R^2, plus ||x - z_0||_Qe^2 if ``qe``
    (the tube-offset term; x : (n,) measured state) and sum_{N-nt<=j<N} ||z_j - r_j||_Qt^2 (the
    terminal-phase weight; nt = 0: none)."""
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
    if qe:
        for a in range(n):
            s = 0.0
            for b in range(n):
                s += Qe[a, b] * (Z[i_out, 0, b] - x[b])
            J += (Z[i_out, 0, a] - x[a]) * s
    for j in range(max(0, N - nt), N):
        for a in range(n):
            s = 0.0
            for b in range(n):
                s += Qt[a, b] * (Z[i_out, j, b] - rf[j * n + b])
            J += (Z[i_out, j, a] - rf[j * n + a]) * s
    return J


# shape: long because it is a numba kernel whose dual loop keeps its state in ~40 arrays
@kernel(
    INT,
    F1,
    F1,
    F1,
    F1,
    F3,
    F3,
    BOOL,
    F3,
    F3,
    F3,
    F2,
    I1,
    I1,
    I2,
    I1,
    F1,
    F1,
    F2,
    F2,
    F1,
    F1,
    F2,
    F2,
    F2,
    INT,
    F3,
    F3,
    I2,
    I1,
    I1,
    I1,
    F2,
    F1,
    I1,
    I1,
    F1,
    F1,
    F1,
    F1,
    F1,
    F1,
    F1,
    F1,
    F1,
    F1,
    F1,
    B1,
    BOOL,
)
def solve_horizon(
    h,
    x,
    rf,
    rfN,
    tb,
    G,
    Gx,
    qe,
    P,
    J0t,
    Cp,
    Mv,
    rs,
    re,
    crow,
    ncr,
    lo,
    hi,
    Q,
    R,
    ebox,
    vmax,
    A,
    B,
    EH,
    toff,
    Jt,
    Rm,
    W,
    wq,
    nupd,
    cok,
    cw,
    cabs,
    counts,
    iters,
    y0,
    y,
    V,
    dV,
    zdir,
    dv,
    r,
    mu,
    e,
    u,
    g,
    inw,
    warm,
):
    """Solve horizon index h at (x, r); returns a status code (plan in ``y``).

    A numba kernel, long on purpose (see the module docstring): the dual loop's state is ~40 arrays.

    ``rf`` is the flattened reference r(k..k+N_max) (certificates: only r_N enters), ``rfN`` the stage
    reference r^N of this horizon (the same array when there is no approach slope); ``Gx``, ``qe``: the
    state map of y0_N and whether the axis has the tube-offset term; the rest are the axis'
    views (:func:`rvhmpc.mpc.step_kernel.axis_views`), its warm-start state and workspaces.
    """
    n = x.shape[0]
    m = R.shape[0]
    p = tb.shape[0]
    N = h + 1
    voff = (G.shape[0] + 1) * n
    if cok[h]:
        margin, scale = cert_eval(h, cw, cabs, tb, rf, N, x)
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
            s += G[h, a, b2] * rfN[b2]
        if qe:
            for b2 in range(n):
                s += Gx[h, a, b2] * x[b2]
        y0[a] = s
    if not warm:
        cold(Jt, Rm, wq, nupd, J0t, h, nz, d)
    elif nupd[h] > REFACTOR_EVERY:
        refactor(Jt, Rm, W, wq, nupd, J0t, h, nz, d, Mv, rs, re, crow, dv, g)
    q = wq[h]
    maxit = ITER_FACTOR * (2 * nrow + d) + ITER_MIN
    it = 0
    gi_steps = 0
    used_gi = False
    for _pass in range(3):
        q = kkt_point(
            h, q, d, n, W, y0, P, Mv, rs, re, crow, lo, hi, tb, toff, p, Rm, e, u, mu, g, y, True, Jt, nupd
        )
        wq[h] = q
        # --- KKT verification of (W, mu, y)
        for i in range(2 * nrow):
            inw[i] = False
        for jj in range(q):
            inw[W[h, jj]] = True
        worst = 0.0
        ok = True
        values(y, N, n, m, voff, toff, A, B, EH, V)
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
            mu[jj] = max(mu[jj], 0.0)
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
                transform(Jt, h, nz, Mv, rs, re, pk, sgp, dv)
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
                    drop_factor(Jt, Rm, W, h, q, kd, d, mu)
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
                values(zdir, N, n, m, voff, toff, A, B, EH, dV)
                for i in range(nrow):
                    k = crow[h, i]
                    V[k] += t * dV[k]
                sp += t * d2
                for j in range(q):
                    mu[j] -= t * r[j]
                mup += t
                if t2 <= t1:
                    if not add_factor(Jt, Rm, h, q, dv, nz, d, g):
                        failed = True
                        break
                    W[h, q] = pc
                    mu[q] = mup
                    inw[pc] = True
                    q += 1
                    nupd[h] += 1
                    break
                inw[W[h, kd]] = False
                drop_factor(Jt, Rm, W, h, q, kd, d, mu)
                nupd[h] += 1
                q -= 1
            if infeasible or failed:
                break
        wq[h] = q
        iters[0] += gi_steps
        gi_steps = 0
        if infeasible:
            if certificate(
                h,
                q,
                d,
                n,
                N,
                W,
                r,
                pc,
                pk,
                Mv,
                rs,
                re,
                crow,
                lo,
                hi,
                tb,
                toff,
                p,
                Cp,
                rf,
                x,
                ebox,
                vmax,
                g,
                cok,
                cw,
                cabs,
            ):
                counts[_C_DINF] += 1
                return ST_INFEASIBLE
            counts[_C_CERTFAIL] += 1
            break
        if failed:
            break
        used_gi = True
    return ST_PENDING
