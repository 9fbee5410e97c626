"""Zero-copy views of the packed kernel data (:mod:`rvhmpc.mpc.kernel_data`) for the compiled step.

Every view is a :func:`rvhmpc.mpc.numba_jit.fview` / ``iview`` (no reference count), built from the
offsets in the header row of an axis.
"""

from __future__ import annotations

import numpy as np

from rvhmpc.mpc import kernel_data as kd
from rvhmpc.mpc.numba_jit import I2, INT, fview, iview, jit_inline, kernel

__all__ = ["axis_views", "step_layout", "step_views", "workspace"]


# shape: long because one view per packed array; the list is the packed layout of kernel_data
@jit_inline
def axis_views(hdr, F, IX, SF, SI, a, Nm):
    """Zero-copy views of axis ``a``'s arrays in the packed buffers (layout of :mod:`kernel_data`)."""
    h = hdr[a]
    n, m, p, D, L1, Cr, nw = h[kd.H_N], h[kd.H_M], h[kd.H_P], h[kd.H_D], h[kd.H_L1], h[kd.H_CR], h[kd.H_NW]
    nr = (Nm + 1) * n
    nzm = Nm * m
    G = fview(F, h[kd.O_G], (Nm, D, nr))
    P = fview(F, h[kd.O_P], (Nm, D, D))
    J0t = fview(F, h[kd.O_J0T], (Nm, nzm, D))
    Cp = fview(F, h[kd.O_CP], (Nm, D, n))
    Mv = fview(F, h[kd.O_MV], (L1, D))
    lo = fview(F, h[kd.O_LO], (L1,))
    hi = fview(F, h[kd.O_HI], (L1,))
    EH = fview(F, h[kd.O_EH], (p, n))
    Eh = fview(F, h[kd.O_EHV], (p,))
    Q = fview(F, h[kd.O_Q], (n, n))
    R = fview(F, h[kd.O_R], (m, m))
    ebox = fview(F, h[kd.O_EBOX], (n,))
    vmax = fview(F, h[kd.O_VMAX], (nzm,))
    A = fview(F, h[kd.O_A], (n, n))
    B = fview(F, h[kd.O_B], (n, m))
    K = fview(F, h[kd.O_K], (m, n))
    umax = fview(F, h[kd.O_UMAX], (m,))
    zlo = fview(F, h[kd.O_ZLO], (n,))
    zhi = fview(F, h[kd.O_ZHI], (n,))
    vlo = fview(F, h[kd.O_VLO], (m,))
    vhi = fview(F, h[kd.O_VHI], (m,))
    Ai = fview(F, h[kd.O_AI], (n, n))
    AiB = fview(F, h[kd.O_AIB], (n, m))
    rs = iview(IX, h[kd.O_RS], (L1,))
    re = iview(IX, h[kd.O_RE], (L1,))
    crow = iview(IX, h[kd.O_CROW], (Nm, Cr))
    ncr = iview(IX, h[kd.O_NCR], (Nm,))
    Jt = fview(SF, h[kd.O_JT], (Nm, nzm, D))
    Rm = fview(SF, h[kd.O_RM], (Nm, nzm, nzm))
    cw = fview(SF, h[kd.O_CW], (Nm, nw))
    cabs = fview(SF, h[kd.O_CABS], (Nm,))
    W = iview(SI, h[kd.O_W], (Nm, nzm))
    wq = iview(SI, h[kd.O_WQ], (Nm,))
    nupd = iview(SI, h[kd.O_NUPD], (Nm,))
    cok = iview(SI, h[kd.O_COK], (Nm,))
    counts = iview(SI, h[kd.O_CNT], (kd.N_COUNTS,))
    iters = iview(SI, h[kd.O_ITER], (1,))
    stamp = iview(SI, h[kd.O_STAMP], (Nm,))
    tick = iview(SI, h[kd.O_TICK], (1,))
    Gx = fview(F, h[kd.O_GX], (Nm, D, n))
    Qe = fview(F, h[kd.O_QE], (n, n))
    Qt = fview(F, h[kd.O_QT], (n, n))
    return (
        G,
        P,
        J0t,
        Cp,
        Mv,
        lo,
        hi,
        EH,
        Eh,
        Q,
        R,
        ebox,
        vmax,
        A,
        B,
        K,
        umax,
        zlo,
        zhi,
        vlo,
        vhi,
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
        Ai,
        AiB,
        stamp,
        tick,
        Gx,
        Qe,
        Qt,
    )


@kernel(I2, INT)
def workspace(hdr, Nm):
    """Scratch arrays sized for the largest axis: views (without reference counts, see
    :func:`rvhmpc.mpc.numba_jit.fview`) of one buffer, which is the last element and keeps them alive."""
    n = hdr[:, kd.H_N].max()
    m = hdr[:, kd.H_M].max()
    D = hdr[:, kd.H_D].max()
    L1 = hdr[:, kd.H_L1].max()
    Cr = hdr[:, kd.H_CR].max()
    p = hdr[:, kd.H_P].max()
    nzm = Nm * m
    sizes = (
        D,
        L1,
        L1,
        D,
        nzm,
        nzm + 1,
        nzm + 1,
        nzm + 1,
        nzm + 1,
        D,
        (Nm + 1) * n,
        Nm * m,
        (Nm + 1) * n,
        p,
        n,
        n,
        n,
        n,
        Nm * n,
        Nm * n,
    )
    tot = 0
    for k in sizes:
        tot += k
    buf = np.zeros(tot)
    o = np.zeros(len(sizes) + 1, np.int64)
    for i in range(len(sizes)):
        o[i + 1] = o[i] + sizes[i]
    return (
        fview(buf, o[0], (D,)),
        fview(buf, o[1], (L1,)),
        fview(buf, o[2], (L1,)),
        fview(buf, o[3], (D,)),
        fview(buf, o[4], (nzm,)),
        fview(buf, o[5], (nzm + 1,)),
        fview(buf, o[6], (nzm + 1,)),
        fview(buf, o[7], (nzm + 1,)),
        fview(buf, o[8], (nzm + 1,)),
        fview(buf, o[9], (D,)),
        np.zeros(2 * Cr, np.bool_),
        fview(buf, o[10], (1, Nm + 1, n)),
        fview(buf, o[11], (1, Nm, m)),
        fview(buf, o[12], ((Nm + 1) * n,)),
        fview(buf, o[13], (p,)),
        fview(buf, o[14], (n,)),
        fview(buf, o[15], (n,)),
        fview(buf, o[16], (n,)),
        fview(buf, o[17], (n,)),
        fview(buf, o[18], (Nm, n)),
        fview(buf, o[19], (Nm, n)),
        buf,
    )


#: ``info`` entries.
I_CODE, I_N, I_LO, I_HI, I_FALLBACK, I_DEADLINE, I_NEVAL, I_PEND_AXIS, I_PEND_H, I_NERR = range(10)
INFO_LEN = 10
#: ``ictl`` entries: previous horizon (0 = none), dN (-1 = all horizons), deadline [ns] (0 = none),
#: reachability bound (1 = on), fresh step (1: copy the inputs and initialise; the kernel clears it).
C_NPREV, C_DN, C_DEADLINE, C_REACH, C_INIT = range(5)
CTL_LEN = 5


#: Entries of the static step layout ``lay`` (offsets into the per-step buffers fb / ib).
(L_X, L_RF, L_SL, L_COST, L_Y, L_JC, L_ZC, L_VC, L_UO, L_FLEN, L_ST, L_EV, L_ORD, L_INFO, L_CTL, L_ILEN) = (
    range(16)
)
LAY_LEN = 16


def step_layout(na: int, Nm: int, nmax: int, mmax: int, Dmax: int) -> np.ndarray:
    """Offsets of the per-step arrays in the float buffer ``fb`` and the int buffer ``ib`` (static)."""
    nr = (Nm + 1) * nmax
    fsz = (
        na * nmax,
        na * nr,
        na * nr,
        na * Nm,
        na * Nm * Dmax,
        Nm,
        na * (Nm + 1) * nmax,
        na * Nm * mmax,
        na * mmax,
    )
    isz = (na * Nm, Nm, Nm, INFO_LEN, CTL_LEN)
    lay = np.zeros(LAY_LEN, dtype=np.int64)
    lay[: L_FLEN + 1] = np.concatenate([[0], np.cumsum(fsz)])
    lay[L_ST : L_ILEN + 1] = np.concatenate([[0], np.cumsum(isz)])
    return lay


@jit_inline
def step_views(lay, fb, ib, na, Nm, nmax, mmax, Dmax):
    """The per-step arrays (views of ``fb``, ``ib`` without reference counts)."""
    nr = (Nm + 1) * nmax
    return (
        fview(fb, lay[L_X], (na, nmax)),
        fview(fb, lay[L_RF], (na, nr)),
        fview(fb, lay[L_SL], (na, nr)),
        fview(fb, lay[L_COST], (na, Nm)),
        fview(fb, lay[L_Y], (na, Nm, Dmax)),
        fview(fb, lay[L_JC], (Nm,)),
        fview(fb, lay[L_ZC], (na, Nm + 1, nmax)),
        fview(fb, lay[L_VC], (na, Nm, mmax)),
        fview(fb, lay[L_UO], (na, mmax)),
        iview(ib, lay[L_ST], (na, Nm)),
        iview(ib, lay[L_EV], (Nm,)),
        iview(ib, lay[L_ORD], (Nm,)),
        iview(ib, lay[L_INFO], (INFO_LEN,)),
        iview(ib, lay[L_CTL], (CTL_LEN,)),
    )
