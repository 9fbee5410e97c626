import numpy as np
from rvhmpc.mpc.numba_jit import jit
from rvhmpc.mpc.step_kernel import axis_views, _workspace, _tube_offsets, _settle
from rvhmpc.mpc import kernel_data as kd

@jit
def probe_settle(hdr, F, I, SF, SI, Nm, a, h, x, rf, reps):
    ax = axis_views(hdr, F, I, SF, SI, a, Nm)
    ws = _workspace(hdr, Nm)
    tb = _tube_offsets(ax[7], ax[8], x, ws[14])
    y = np.zeros(hdr[a, kd.H_D])
    s = 0.0
    for k in range(reps):
        st, J = _settle(ax, hdr[a, kd.H_TOFF], h, x, rf, rf, False, tb, ws, y)
        s += J
    return s

@jit
def probe_matvec(hdr, F, I, SF, SI, Nm, a, h, rf, reps):
    ax = axis_views(hdr, F, I, SF, SI, a, Nm)
    G = ax[0]
    n = hdr[a, kd.H_N]; m = hdr[a, kd.H_M]
    N = h + 1
    d = n + N * m
    nrN = (N + 1) * n
    y0 = np.zeros(d)
    s = 0.0
    for k in range(reps):
        for i in range(d):
            t = 0.0
            for b in range(nrN):
                t += G[h, i, b] * rf[b]
            y0[i] = t
        s += y0[0]
    return s

from rvhmpc.mpc.qp_kernel import solve_horizon, values, plan_cost

@jit
def probe_parts(hdr, F, I, SF, SI, Nm, a, h, x, rf, reps, which):
    ax = axis_views(hdr, F, I, SF, SI, a, Nm)
    (G, P, J0t, Cp, Mv, lo, hi, EH, Eh, Q, R, ebox, vmax, A, B, K, umax, zlo, zhi, vlo, vhi, rs, re, crow,
     ncr, Jt, Rm, cw, cabs, W, wq, nupd, cok, counts, iters) = ax
    ws = _workspace(hdr, Nm)
    y0, V, dV, zdir, dv, r, mu, e, u, g, inw, Zs, Us, rfN_buf, _tb, _l1, _l2, _l3, _l4, _buf = ws
    tb = _tube_offsets(EH, Eh, x, ws[14])
    y = np.zeros(hdr[a, kd.H_D])
    n = x.shape[0]; m = R.shape[0]; toff = hdr[a, kd.H_TOFF]
    s = 0.0
    for k in range(reps):
        if which == 0:
            st = solve_horizon(h, x, rf, rf, tb, G, P, J0t, Cp, Mv, rs, re, crow, ncr, lo, hi, Q, R, ebox, vmax,
                               A, B, EH, toff, Jt, Rm, W, wq, nupd, cok, cw, cabs, counts, iters, y0, y, V,
                               dV, zdir, dv, r, mu, e, u, g, inw, True)
            s += st
        elif which == 1:
            values(y, h + 1, n, m, (Nm + 1) * n, toff, A, B, EH, V)
            s += V[0]
        else:
            s += plan_cost(n, m, h + 1, y, A, B, rf, Q, R, Zs, Us, 0)
    return s, wq[h]
