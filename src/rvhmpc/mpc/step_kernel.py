"""The whole controller step in one compiled call: every axis, the window of eq. (7g), the proofs of
infeasibility, the joint pick of N* (eq. 13), the fallback widening and the applied input.

Entry points (called from :mod:`rvhmpc.mpc.engine` and :mod:`rvhmpc.mpc.backends`):

* :func:`control_step` -- one step of :class:`rvhmpc.mpc.vhmpc.RobustVHMPC` with the fast layer;
* :func:`solve_axis_packed` -- a list of horizons of one axis (the per-horizon ``FastSolver``).

Per horizon N and axis, work goes from cheap to expensive: the interval reachability bound
(:mod:`rvhmpc.mpc.reach`, O(n^2)), a stored Farkas certificate (O(p + n)), then the warm-started dual
active-set kernel (:mod:`rvhmpc.mpc.qp_kernel`). Once one axis is proven infeasible at N, N is infeasible
for the joint problem and the remaining axes of N are marked ``SKIPPED`` (the Python layer solves them
only if a caller asks for their cost).

**Search order and deadline.** The horizons of the window are evaluated from its centre N*_{k-1} - 1
outwards (N*-1, N*, N*-2, N*+1, ...; on a first step from the shortest horizon the reachability bound
does not reject), the order most likely to find the winner first. Without a deadline the whole window is
evaluated and the pick is exactly eq. (13) over it; the order changes nothing. With a deadline
(``deadline_ns`` > 0, CLOCK_MONOTONIC) the clock is read after each horizon; once it has passed, the search
stops and the best feasible horizon found so far is used (none: the caller applies its safe input).

**Fallback widening.** If no horizon of the window is feasible, the window grows by one on each side until
a feasible horizon is found or it covers [1, N_max] (the paper's practical extension).

Results are written into caller-allocated arrays; ``info`` receives the outcome (``R_*`` codes). A horizon
the QP kernel cannot settle (``PENDING``, rare) ends the call with ``R_NEED_DAQP``: the caller solves the
pending entries by DAQP, writes them into the same arrays and calls again with the same arguments; the
search is idempotent and resumes where it stopped.
"""

# shape: long because one compiled step: its inlined helpers live in the module numba caches with it

from __future__ import annotations

import numpy as np

from rvhmpc.mpc import kernel_data as kd
from rvhmpc.mpc.gi_factor import cold, seed
from rvhmpc.mpc.kernel_views import (
    C_DEADLINE,
    C_DN,
    C_INIT,
    C_NPREV,
    C_REACH,
    I_CODE,
    I_DEADLINE,
    I_HI,
    I_LO,
    I_N,
    I_NERR,
    I_NEVAL,
    I_PEND_AXIS,
    I_PEND_H,
    axis_views,
    step_layout,
    step_views,
    workspace,
)
from rvhmpc.mpc.numba_jit import (
    BOOL,
    F1,
    F2,
    F3,
    I1,
    I2,
    INT,
    jit,
    jit_exact,
    jit_inline,
    kernel,
    kernel_exact,
    monotonic_ns,
)
from rvhmpc.mpc.qp_kernel import plan_cost, solve_horizon
from rvhmpc.mpc.reach import reach_backward, reach_bound, reach_forward
from rvhmpc.mpc.search_kernel import best as pick_best
from rvhmpc.mpc.search_kernel import centre, next_horizon, window
from rvhmpc.mpc.status import HorizonStatus

__all__ = [
    "R_FOUND",
    "R_INVALID",
    "R_NEED_DAQP",
    "R_NONE",
    "axis_plan",
    "control_step",
    "solve_axis_packed",
    "step_layout",
]

#: Outcome codes written to ``info[I_CODE]``.
R_FOUND, R_NONE, R_INVALID, R_NEED_DAQP = 0, 1, 2, 3
_PENDING = int(HorizonStatus.PENDING)
_OPT_DAQP = int(HorizonStatus.OPTIMAL_DAQP)
_INFEASIBLE = int(HorizonStatus.INFEASIBLE)
_ERROR = int(HorizonStatus.ERROR)
_SKIPPED = int(HorizonStatus.SKIPPED)
_C_COLD = kd.COUNT_NAMES.index("kernel-cold-retry")
_C_FALLBACK = kd.COUNT_NAMES.index("kernel-fallback")
_C_REACH = kd.COUNT_NAMES.index("reach-bound")
_C_SKIP = kd.COUNT_NAMES.index("skipped")
_C_SEED = kd.COUNT_NAMES.index("seeded")


@jit_inline
def _reach(ax, backward, x, rf, Nm, ok, ws):
    """The reachability bounds of :mod:`rvhmpc.mpc.reach` for one axis (views ``ax``) into ``ok``."""
    A, B, zlo, zhi, vlo, vhi = ax[13], ax[14], ax[17], ax[18], ax[19], ax[20]
    ebox, Ai, AiB = ax[11], ax[35], ax[36]
    n = x.shape[0]
    reach_bound(
        x,
        rf,
        A,
        B,
        Ai,
        AiB,
        backward,
        zlo,
        zhi,
        vlo,
        vhi,
        ebox,
        Nm,
        ok,
        ws[19][:, :n],
        ws[20][:, :n],
        ws[15],
        ws[16],
        ws[17],
        ws[18],
    )


@jit_inline
def _stage_reference(rf, sf, N, n, out):
    """r^N_j = r_j + (N - j) s_j for j = 0..N, flattened into ``out`` (the approach slope)."""
    for j in range(N + 1):
        w = float(N - j)
        for i in range(n):
            out[j * n + i] = rf[j * n + i] + w * sf[j * n + i]
    return out


@jit_inline
def _tube_offsets(EH, Eh, x, tb):
    """tb = E_H x - E_h (eq. 7b as E_H z_0 >= tb)."""
    for k in range(Eh.shape[0]):
        s = -Eh[k]
        for a in range(x.shape[0]):
            s += EH[k, a] * x[a]
        tb[k] = s
    return tb[: Eh.shape[0]]


# shape: long because one inlined compiled unit: splitting it adds numba call boundaries inside the step
@jit_inline
def _settle(ax, toff, qe, nt, h, x, rf, sf, has_slope, tb, ws, y):
    """Solve horizon index h of one axis: dual active set, one cold retry; returns (status, cost).

    ``qe``: the axis has the tube-offset term (header ``H_QE``); ``nt``: the stages of its terminal-phase
    weight (header ``H_NT``, 0 = none). The plan of an optimal horizon is in ``y``
    and in the workspace plan arrays ``ws[11]``, ``ws[12]``.
    """
    (
        G,
        P,
        J0t,
        Cp,
        Mv,
        lo,
        hi,
        EH,
        _Eh,
        Q,
        R,
        ebox,
        vmax,
        A,
        B,
        _K,
        _umax,
        _zlo,
        _zhi,
        _vlo,
        _vhi,
        rs,
        re,
        crow,
        ncr,
        Jt,
        Rm,
        cw,
        cabs,
        W,
        wq,
        nupd,
        cok,
        counts,
        iters,
        _Ai,
        _AiB,
        stamp,
        tick,
        Gx,
        Qe,
        Qt,
    ) = ax
    y0, V, dV, zdir, dv, r, mu, e, u, g, inw, Zs, Us, rfN_buf, _tb, _l1, _l2, _l3, _l4, _fl, _fh, _buf = ws
    n = x.shape[0]
    m = R.shape[0]
    N = h + 1
    Nm = stamp.shape[0]
    rfN = _stage_reference(rf, sf, N, n, rfN_buf) if has_slope else rf
    now = tick[0]
    if not cok[h] and now - stamp[h] > 1:  # own warm start stale: reuse a neighbour's active set
        voff = (Nm + 1) * n
        if h + 1 < Nm and stamp[h + 1] == now - 1 and stamp[h + 1] > 0:
            seed(Jt, Rm, W, wq, nupd, J0t, h, h + 1, 1, n, m, voff, toff, crow, ncr, Mv, rs, re, dv, g)
            counts[_C_SEED] += 1
        elif h > 0 and stamp[h - 1] == now:
            seed(Jt, Rm, W, wq, nupd, J0t, h, h - 1, 0, n, m, voff, toff, crow, ncr, Mv, rs, re, dv, g)
            counts[_C_SEED] += 1
        elif h + 1 < Nm and stamp[h + 1] == now:
            seed(Jt, Rm, W, wq, nupd, J0t, h, h + 1, 0, n, m, voff, toff, crow, ncr, Mv, rs, re, dv, g)
            counts[_C_SEED] += 1
    stamp[h] = now
    st = _PENDING
    for warm in (True, False):
        st = solve_horizon(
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
        )
        if st != _PENDING:
            break
        if warm:
            counts[_C_COLD] += 1
    if st == _PENDING:
        counts[_C_FALLBACK] += 1
        cold(Jt, Rm, wq, nupd, J0t, h, N * m, n + N * m)
        return st, np.inf
    if st < _INFEASIBLE:
        J = plan_cost(n, m, N, y, A, B, rfN, Q, R, Zs, Us, 0, x, Qe, qe, Qt, nt)
        if np.isfinite(J):
            return st, J
        st = _ERROR
    y[:] = 0.0
    return st, np.inf


@kernel(I2, F1, I1, F1, I1, INT, INT, I1, F1, F1, F1, BOOL, BOOL, I1, F1, F2, F3, F3)
def solve_axis_packed(hdr, F, IX, SF, SI, a, Nm, hs, x, rf, sf, has_slope, use_reach, status, cost, Y, Z, U):
    """Solve the horizon indices ``hs`` (N - 1, any order, duplicates allowed) of axis ``a`` at (x, r).

    Writes ``status`` (H,) int64 (:class:`HorizonStatus` codes; ``PENDING`` = hand to DAQP), ``cost`` (H,),
    the plans ``Y`` (H, D), and for optimal horizons ``Z`` (H, N_max+1, n) and ``U`` (H, N_max, m).
    ``sf``: flattened slope (read only if ``has_slope``); ``use_reach``: apply the reachability bound.
    """
    ax = axis_views(hdr, F, IX, SF, SI, a, Nm)
    ws = workspace(hdr[a : a + 1], Nm)
    EH, Eh = ax[7], ax[8]
    tb = _tube_offsets(EH, Eh, x, ws[14])
    counts = ax[33]
    ax[38][0] += 1  # tick
    ok = np.ones(Nm, np.int8)
    if use_reach and hdr[a, kd.H_REACH]:
        _reach(ax, hdr[a, kd.H_BACK] != 0, x, rf, Nm, ok, ws)
    n = x.shape[0]
    for i in range(hs.shape[0]):
        h = hs[i]
        y = Y[i]
        if not ok[h]:
            counts[_C_REACH] += 1
            status[i] = _INFEASIBLE
            cost[i] = np.inf
            y[:] = 0.0
            continue
        st, J = _settle(
            ax, hdr[a, kd.H_TOFF], hdr[a, kd.H_QE] != 0, hdr[a, kd.H_NT], h, x, rf, sf, has_slope, tb, ws, y
        )
        status[i] = st
        cost[i] = J
        if st < _INFEASIBLE and st != _PENDING:
            Zs, Us = ws[11], ws[12]
            for j in range(h + 2):  # element loops: a slice assignment compiles shape-error formatting
                for c in range(n):
                    Z[i, j, c] = Zs[0, j, c]
            for j in range(h + 1):
                for c in range(Us.shape[2]):
                    U[i, j, c] = Us[0, j, c]


@jit_inline
def _evaluate(hdr, F, IX, SF, SI, X, RF, SL, has_slope, reach, TB, ws, h, status, cost, Y, Nm):
    """All axes of horizon index h (cheap proofs first, skip after the first infeasible axis).

    ``reach`` = (ok, FL, FH): forward verdicts (0 rejected, 1 kept, 2 kept by both passes) and intervals;
    the backward pass of a kept horizon runs here, once. Returns the index of an axis left ``PENDING``
    (to be solved by DAQP), or -1.
    """
    na = hdr.shape[0]
    reach_ok, FLa, FHa = reach
    dead = False
    for a in range(na):
        st = status[a, h]
        if st == _PENDING and reach_ok[a, h] == 1:
            reach_ok[a, h] = 2
            if hdr[a, kd.H_BACK]:
                ax = axis_views(hdr, F, IX, SF, SI, a, Nm)
                n = hdr[a, kd.H_N]
                if reach_backward(
                    h,
                    RF[a, : (Nm + 1) * n],
                    ax[35],
                    ax[36],
                    ax[17],
                    ax[18],
                    ax[19],
                    ax[20],
                    FLa[a, :, :n],
                    FHa[a, :, :n],
                    ws[15][:n],
                    ws[16][:n],
                    ws[17][:n],
                    ws[18][:n],
                ):
                    reach_ok[a, h] = 0
        if st == _PENDING and not reach_ok[a, h]:
            status[a, h] = _INFEASIBLE
            cost[a, h] = np.inf
            SI[hdr[a, kd.O_CNT] + _C_REACH] += 1
            st = _INFEASIBLE
        if st >= _INFEASIBLE and st != _SKIPPED:
            dead = True
    for a in range(na):
        if status[a, h] != _PENDING:
            continue
        if dead:
            status[a, h] = _SKIPPED
            cost[a, h] = np.inf
            SI[hdr[a, kd.O_CNT] + _C_SKIP] += 1
            continue
        ax = axis_views(hdr, F, IX, SF, SI, a, Nm)
        n = hdr[a, kd.H_N]
        p = hdr[a, kd.H_P]
        st, J = _settle(
            ax,
            hdr[a, kd.H_TOFF],
            hdr[a, kd.H_QE] != 0,
            hdr[a, kd.H_NT],
            h,
            X[a, :n],
            RF[a, : (Nm + 1) * n],
            SL[a, : (Nm + 1) * n],
            has_slope,
            TB[a, :p],
            ws,
            Y[a, h],
        )
        if st == _PENDING:
            return a
        status[a, h] = st
        cost[a, h] = J
        if st >= _INFEASIBLE:
            dead = True
    return -1


@jit_exact
def _copy_inputs(hdr, Nm, xs, rs, ss, has_slope, X, RF, SL):
    """The caller's per-axis arrays into the packed input views (the first N_max + 1 rows of r, s)."""
    for a in range(hdr.shape[0]):
        n = hdr[a, kd.H_N]
        x, r = xs[a], rs[a]
        for i in range(n):
            X[a, i] = x[i]
        for j in range(Nm + 1):
            for i in range(n):
                RF[a, j * n + i] = r[j, i]
        if has_slope:
            s = ss[a]
            for j in range(Nm + 1):
                for i in range(n):
                    SL[a, j * n + i] = s[j, i]


@kernel_exact(I2, F2, F2, F2, BOOL, INT)
def _inputs_finite(hdr, X, RF, SL, has_slope, Nm):
    for a in range(hdr.shape[0]):
        n = hdr[a, kd.H_N]
        for i in range(n):
            if not np.isfinite(X[a, i]):
                return False
        for b in range((Nm + 1) * n):
            if not np.isfinite(RF[a, b]) or (has_slope and not np.isfinite(SL[a, b])):
                return False
    return True


@jit_inline
def _prepare(hdr, F, IX, SF, SI, X, RF, use_reach, Nm, reach, TB, ws):
    """Per axis: tube offsets E_H x - E_h and the forward reachability verdict of every horizon."""
    reach_ok, FLa, FHa = reach
    for a in range(hdr.shape[0]):
        ax = axis_views(hdr, F, IX, SF, SI, a, Nm)
        ax[38][0] += 1  # tick: one more call of this axis
        n = hdr[a, kd.H_N]
        x = X[a, :n]
        _tube_offsets(ax[7], ax[8], x, TB[a])
        if use_reach and hdr[a, kd.H_REACH]:
            reach_forward(
                x,
                RF[a, : (Nm + 1) * n],
                ax[13],
                ax[14],
                ax[17],
                ax[18],
                ax[19],
                ax[20],
                ax[11],
                Nm,
                reach_ok[a],
                FLa[a, :, :n],
                FHa[a, :, :n],
                ws[15][:n],
                ws[16][:n],
                ws[17][:n],
                ws[18][:n],
            )
        else:
            reach_ok[a, :] = 2


@jit_inline
def _applied_input(hdr, F, IX, SF, SI, Nm, X, RF, SL, has_slope, Y, h, Zc, Vc, Uo, ws):
    """Plan of the chosen horizon into Zc, Vc and u = v_0 + K (x - z_0) clipped to U (eq. 3) into Uo."""
    N = h + 1
    for a in range(hdr.shape[0]):
        ax = axis_views(hdr, F, IX, SF, SI, a, Nm)
        A, B, K, umax, Q, R = ax[13], ax[14], ax[15], ax[16], ax[9], ax[10]
        n, m = hdr[a, kd.H_N], hdr[a, kd.H_M]
        rf = RF[a, : (Nm + 1) * n]
        rfN = _stage_reference(rf, SL[a, : (Nm + 1) * n], N, n, ws[13]) if has_slope else rf
        plan_cost(
            n,
            m,
            N,
            Y[a, h],
            A,
            B,
            rfN,
            Q,
            R,
            Zc,
            Vc,
            a,
            X[a, :n],
            ax[40],
            hdr[a, kd.H_QE] != 0,
            ax[41],
            hdr[a, kd.H_NT],
        )
        for i in range(m):
            s = Vc[a, 0, i]
            for j in range(n):
                s += K[i, j] * (X[a, j] - Zc[a, 0, j])
            if not np.isfinite(s):
                s = 0.0
            Uo[a, i] = min(max(s, -umax[i]), umax[i])


@jit_inline
def _visit(
    hdr, F, IX, SF, SI, Nm, X, RF, SL, has_slope, reach, TB, ws, N, mark, status, cost, Y, evalm, order, info
):
    """Evaluate horizon N (if not yet) and record it; returns 1 if an entry is left for DAQP, 2 if the
    evaluation was fresh, 0 if it was already done."""
    h = N - 1
    fresh = evalm[h] == 0
    a = _evaluate(hdr, F, IX, SF, SI, X, RF, SL, has_slope, reach, TB, ws, h, status, cost, Y, Nm)
    if a >= 0:
        info[I_PEND_AXIS] = a
        info[I_PEND_H] = h
        return 1
    if fresh:
        evalm[h] = mark
        order[info[I_NEVAL]] = N
        info[I_NEVAL] += 1
        return 2
    return 0


# shape: long because the compiled entry point lays out every axis's work in one call
@jit  # fastmath as its inlined evaluation helpers were; eq. 13's pick is in the exact search_kernel
def control_step(hdr, F, IX, SF, SI, Nm, lay, fb, ib, xs, rs, ss, has_slope, gamma):
    """One controller step over every axis (see the module docstring); results in ``fb`` / ``ib``.

    Parameters
    ----------
    hdr, F, IX, SF, SI, Nm : the packed axes (:class:`rvhmpc.mpc.kernel_data.PackedAxes`) and N_max.
    lay : (LAY_LEN,) int64  :func:`step_layout` of the per-step buffers.
    fb : float64 buffer with (views by ``step_views``) X (n_axes, n_max) states x_i(k); RF, SL
        (n_axes, (N_max+1) n_max) flattened references and slopes; cost (n_axes, N_max) J_i; Y
        (n_axes, N_max, D_max) plans; jcost (N_max,) joint costs; Zc, Vc, Uo the chosen plan
        ((n_axes, N_max+1, n_max), (n_axes, N_max, m_max)) and applied input (n_axes, m_max).
    ib : int64 buffer with status (n_axes, N_max) HorizonStatus codes; evalm (N_max,) 1 window, 2 widening;
        order (N_max,) evaluated N in order; info (INFO_LEN,) outcome; ictl (CTL_LEN,) [N*_{k-1} (0 = none),
        dN (-1 = all), deadline [ns] (0 = none), reach bound on, fresh]; zero on a fresh step except ictl.
    xs, rs, ss : tuples (one entry per axis) of the states (n_i,), references (>= N_max+1, n_i) and slopes
        (C-contiguous float64); copied into X, RF, SL on a fresh step (``ss`` read only if ``has_slope``).
    has_slope : bool
    gamma : float  weight of N (eq. 6).
    """
    na = hdr.shape[0]
    nmax, mmax, Dmax = hdr[:, kd.H_N].max(), hdr[:, kd.H_M].max(), hdr[:, kd.H_D].max()
    X, RF, SL, cost, Y, jcost, Zc, Vc, Uo, status, evalm, order, info, ictl = step_views(
        lay, fb, ib, na, Nm, nmax, mmax, Dmax
    )
    if ictl[C_INIT]:
        _copy_inputs(hdr, Nm, xs, rs, ss, has_slope, X, RF, SL)
        cost[:, :] = np.inf
        jcost[:] = np.inf
        ictl[C_INIT] = 0
    if not _inputs_finite(hdr, X, RF, SL, has_slope, Nm):
        info[I_CODE] = R_INVALID
        return
    n_prev, deadline = ictl[C_NPREV], ictl[C_DEADLINE]
    lo, hi = window(n_prev, ictl[C_DN], Nm)
    info[I_LO], info[I_HI] = lo, hi
    ws = workspace(hdr, Nm)
    reach = (np.ones((na, Nm), np.int8), np.zeros((na, Nm, nmax)), np.zeros((na, Nm, nmax)))
    TB = np.empty((na, max(1, hdr[:, kd.H_P].max())))
    _prepare(hdr, F, IX, SF, SI, X, RF, ictl[C_REACH] != 0, Nm, reach, TB, ws)
    c = centre(n_prev, lo, hi, reach[0])
    sq = np.array([0, 1, 0, lo, hi])
    hit = False
    while True:  # one call site of the (inlined) evaluation: the window, then the fallback widening
        N = next_horizon(sq, c, Nm, evalm, status, cost, gamma, jcost, info)
        if N < 0:
            break
        if N == 0:
            continue
        v = _visit(
            hdr,
            F,
            IX,
            SF,
            SI,
            Nm,
            X,
            RF,
            SL,
            has_slope,
            reach,
            TB,
            ws,
            N,
            sq[1],
            status,
            cost,
            Y,
            evalm,
            order,
            info,
        )
        if v == 1:
            info[I_CODE] = R_NEED_DAQP
            return
        if v == 2 and deadline > 0 and monotonic_ns() >= deadline:
            hit = True
            break
    info[I_DEADLINE] = 1 if hit else 0
    info[I_NERR] = 0
    for a in range(na):
        for h in range(Nm):
            info[I_NERR] += status[a, h] == _ERROR
    best = pick_best(evalm, status, cost, gamma, jcost)
    if best < 0:
        info[I_CODE] = R_NONE
        info[I_N] = 0
        return
    info[I_CODE], info[I_N] = R_FOUND, best + 1
    _applied_input(hdr, F, IX, SF, SI, Nm, X, RF, SL, has_slope, Y, best, Zc, Vc, Uo, ws)


@kernel(I2, F1, I1, F1, I1, INT, INT, INT, F1, F1, F1, F1, BOOL, F3, F3)
def axis_plan(hdr, F, IX, SF, SI, a, Nm, h, y, x, rf, sf, has_slope, Z, U):
    """Plan z_0..z_N, v_0..v_{N-1} of horizon index h of axis ``a`` from its decision vector ``y`` into
    Z[0], U[0]; returns its cost (eq. 6 without gamma N, against r^N, with the tube-offset term at the
    state ``x`` if the axis has one)."""
    ax = axis_views(hdr, F, IX, SF, SI, a, Nm)
    n, m = hdr[a, kd.H_N], hdr[a, kd.H_M]
    N = h + 1
    rfN = _stage_reference(rf, sf, N, n, np.empty((Nm + 1) * n)) if has_slope else rf
    return plan_cost(
        n,
        m,
        N,
        y,
        ax[13],
        ax[14],
        rfN,
        ax[9],
        ax[10],
        Z,
        U,
        0,
        x,
        ax[40],
        hdr[a, kd.H_QE] != 0,
        ax[41],
        hdr[a, kd.H_NT],
    )
