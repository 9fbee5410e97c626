import numpy as np
from numba import njit
from rvhmpc.mpc.numba_jit import jit
from rvhmpc.mpc.step_kernel import axis_views

@njit(cache=True, no_cpython_wrapper=True)
def callee(G, P, J0t, Cp, Mv, lo, hi, EH, Eh, Q, R, ebox, vmax, A, B, K, umax, zlo, zhi, vlo, vhi, rs, re,
            crow, ncr, Jt, Rm, cw, cabs, W, wq, nupd, cok, counts, iters, k):
    s = 0.0
    for i in range(k % 7):
        for j in range(i):
            s += G[0, j, i] * P[0, i, j] + Mv[i, j] * Jt[0, i, j] - Rm[0, i, j]
            if s > 1e300:
                s += A[0, 0] + B[0, 0] + Q[0, 0] + R[0, 0] + lo[0] + hi[0] + EH[0, 0] + Eh[0] + ebox[0] + vmax[0] + K[0, 0] + umax[0] + zlo[0] + zhi[0] + vlo[0] + vhi[0] + rs[0] + re[0] + crow[0, 0] + ncr[0] + cw[0, 0] + cabs[0] + W[0, 0] + wq[0] + nupd[0] + cok[0] + counts[0] + iters[0] + J0t[0, 0, 0] + Cp[0, 0, 0]
    return s

@jit
def probe_call(hdr, F, I, SF, SI, Nm, reps):
    ax = axis_views(hdr, F, I, SF, SI, 0, Nm)
    (G, P, J0t, Cp, Mv, lo, hi, EH, Eh, Q, R, ebox, vmax, A, B, K, umax, zlo, zhi, vlo, vhi, rs, re, crow,
     ncr, Jt, Rm, cw, cabs, W, wq, nupd, cok, counts, iters) = ax
    s = 0.0
    for k in range(reps):
        s += callee(G, P, J0t, Cp, Mv, lo, hi, EH, Eh, Q, R, ebox, vmax, A, B, K, umax, zlo, zhi, vlo, vhi, rs, re,
                    crow, ncr, Jt, Rm, cw, cabs, W, wq, nupd, cok, counts, iters, k)
    return s
