"""Offline data of the compiled kernels, packed for one call per control step.

Per axis, :func:`build_axis_data` derives from the condensed problem (:mod:`rvhmpc.mpc.condensed`) the
arrays the Goldfarb-Idnani kernel (:mod:`rvhmpc.mpc.qp_kernel`) and the reachability bound need.
:func:`pack_axes` concatenates the arrays of every axis into four flat buffers -- static floats ``F``,
static integers ``IX``, warm-start floats ``SF`` and warm-start integers ``SI`` -- and writes the offsets
and dimensions of every array into an integer header (one row per axis, columns named by the ``H_*``
constants below). The compiled code rebuilds zero-copy views from the header (:func:`axis_views` in
:mod:`rvhmpc.mpc.step_kernel`), so a control step over three axes is one call with a dozen arguments
instead of a hundred.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from rvhmpc.mpc.condensed import CondensedAxis

__all__ = ["COUNT_NAMES", "AxisKernelData", "PackedAxes", "build_axis_data", "pack_axes", "tube_halfwidths"]

#: Names of the per-axis path counters (``counts`` in the integer warm-start buffer).
COUNT_NAMES = (
    "verified",
    "dual-active-set",
    "dual-infeasible",
    "certificate",
    "kernel-fallback",
    "kernel-cold-retry",
    "kernel-iter-limit",
    "kernel-verify-failed",
    "kernel-cert-inconclusive",
    "reach-bound",
    "skipped",
    "seeded",
)
N_COUNTS = len(COUNT_NAMES)

# Header columns: dimensions, then offsets of each array into its buffer.
(
    H_N,
    H_M,
    H_P,
    H_D,
    H_L1,
    H_CR,
    H_TOFF,
    H_NW,
    H_REACH,
    H_BACK,
    H_QE,
    O_G,
    O_P,
    O_J0T,
    O_CP,
    O_MV,
    O_LO,
    O_HI,
    O_EH,
    O_EHV,
    O_Q,
    O_R,
    O_EBOX,
    O_VMAX,
    O_A,
    O_B,
    O_K,
    O_UMAX,
    O_ZLO,
    O_ZHI,
    O_VLO,
    O_VHI,
    O_AI,
    O_AIB,
    O_GX,
    O_QE,
    O_RS,
    O_RE,
    O_CROW,
    O_NCR,
    O_JT,
    O_RM,
    O_CW,
    O_CABS,
    O_W,
    O_WQ,
    O_NUPD,
    O_COK,
    O_CNT,
    O_ITER,
    O_STAMP,
    O_TICK,
    H_NT,
    O_QT,
) = range(54)
HDR_LEN = 54

_STATIC_F = (
    "G",
    "P",
    "J0t",
    "Cp",
    "Mv",
    "lo",
    "hi",
    "EH",
    "Eh",
    "Q",
    "R",
    "ebox",
    "vmax",
    "A",
    "B",
    "K",
    "u_max",
    "z_lo",
    "z_hi",
    "v_lo",
    "v_hi",
    "Ai",
    "AiB",
    "Gx",
    "Qe",
    "Qt",
)
_STATIC_F_COLS = (
    O_G,
    O_P,
    O_J0T,
    O_CP,
    O_MV,
    O_LO,
    O_HI,
    O_EH,
    O_EHV,
    O_Q,
    O_R,
    O_EBOX,
    O_VMAX,
    O_A,
    O_B,
    O_K,
    O_UMAX,
    O_ZLO,
    O_ZHI,
    O_VLO,
    O_VHI,
    O_AI,
    O_AIB,
    O_GX,
    O_QE,
    O_QT,
)
#: Largest condition number of A for which the backward reachability bound is used.
MAX_COND_A = 1e8
_STATIC_I = ("rows_s", "rows_e", "crow", "ncr")
_STATIC_I_COLS = (O_RS, O_RE, O_CROW, O_NCR)


@dataclass(frozen=True)
class AxisKernelData:
    """Static arrays of one axis (built once by :func:`build_axis_data`).

    Attributes
    ----------
    G, Gx : (N_max, D, (N_max+1) n), (N_max, D, n)
                                  equality-constrained optimum maps, y0_N = G[N-1] r_flat + Gx[N-1] x.
    P : (N_max, D, D)             projected inverse Hessians (of H_N with the tube-offset block).
    J0t : (N_max, N_max m, D)     transposed Goldfarb-Idnani factors J = Z L^{-T} of the empty active set.
    Qe : (n, n)                   tube-offset weight of :class:`rvhmpc.mpc.types.AxisQP`; ``qe``: Qe != 0
                                  (without it the kernels skip the Gx x product and the offset cost).
    Qt : (n, n)                   terminal-phase weight on stages max(0, N - Nt) .. N - 1 (its share of
                                  H_N and G is offline; the kernels add it to the plan's cost); ``Nt``.
    Cp : (N_max, D, n)            pseudo-inverses of the terminal maps C_N (certificates).
    Mv : (L1, D)                  value-vector map; rows_s, rows_e: (L1,) column support of each row.
    crow : (N_max, Cr)            value rows with a finite bound, per horizon; ncr: (N_max,) their count.
    lo, hi : (L1,)                common bounds (tube lower bounds replaced online by E_H x - E_h).
    EH, Eh : (p, n), (p,)         tube E = {e : EH e <= Eh}.
    Q, R : (n, n), (m, m)         weights of eq. (6).
    ebox : (n,)                   max |e_i| over E.
    vmax : (N_max m,)             max |v| allowed by the tightened input box.
    A, B, K : (n, n), (n, m), (m, n)   dynamics and tube feedback (eq. 3).
    u_max : (m,)                  bound of the applied input, |u| <= u_max (U; +inf = none).
    z_lo, z_hi, v_lo, v_hi        tightened boxes X - E and U - K E (reachability bound).
    Ai, AiB : (n, n), (n, m)      A^{-1} and A^{-1} B (backward reachability bound; zeros if not used).
    reach : bool                  the reachability bound is usable (E and the input box bounded).
    backward : bool               A is invertible (cond <= MAX_COND_A): the backward bound is used too.
    """

    G: NDArray[np.float64]
    Gx: NDArray[np.float64]
    Qe: NDArray[np.float64]
    P: NDArray[np.float64]
    J0t: NDArray[np.float64]
    Cp: NDArray[np.float64]
    Mv: NDArray[np.float64]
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
    K: NDArray[np.float64]
    u_max: NDArray[np.float64]
    z_lo: NDArray[np.float64]
    z_hi: NDArray[np.float64]
    v_lo: NDArray[np.float64]
    v_hi: NDArray[np.float64]
    Ai: NDArray[np.float64]
    AiB: NDArray[np.float64]
    rows_s: NDArray[np.int64]
    rows_e: NDArray[np.int64]
    crow: NDArray[np.int64]
    ncr: NDArray[np.int64]
    n: int
    m: int
    p: int
    D: int
    L1: int
    toff: int
    reach: bool
    backward: bool
    qe: bool
    Qt: NDArray[np.float64]
    Nt: int


def tube_halfwidths(EH: NDArray[np.float64], Eh: NDArray[np.float64]) -> NDArray[np.float64]:
    """max |e_i| over E = {EH e <= Eh}, per component (2n LPs); inf where E is unbounded or empty."""
    n = EH.shape[1]
    out = np.zeros(n)
    for i in range(n):
        for sgn in (1.0, -1.0):
            c = np.zeros(n)
            c[i] = -sgn
            res = linprog(c, A_ub=EH, b_ub=Eh, bounds=[(None, None)] * n, method="highs")
            out[i] = max(out[i], abs(res.x[i])) if res.status == 0 else np.inf
    return out


def _row_lists(c: CondensedAxis, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> tuple:
    """Per horizon, the value rows with a finite bound (tube rows always): (crow, ncr)."""
    n, m, Nm = c.n, c.m, c.N_max
    lists = []
    for N in range(1, Nm + 1):
        cand = list(range(N * n)) + [c.voff + i for i in range(N * m)] + list(range(c.toff, c.dummy))
        lists.append([k for k in cand if c.toff <= k < c.dummy or np.isfinite(lo[k]) or np.isfinite(hi[k])])
    crow = np.zeros((Nm, max(len(rl) for rl in lists)), dtype=np.int64)
    ncr = np.array([len(rl) for rl in lists], dtype=np.int64)
    for h, rl in enumerate(lists):
        crow[h, : len(rl)] = rl
    return crow, ncr


# shape: long because one packed record per field of the layout, written in order
def build_axis_data(c: CondensedAxis, qp, u_max: NDArray[np.float64] | None = None) -> AxisKernelData:
    """Offline data of one axis from its condensed problem (O(N_max^4) flops, a few ms).

    Parameters
    ----------
    c : CondensedAxis
    qp : AxisQP
        The problem ``c`` was condensed from (dynamics, tube, weights, boxes).
    u_max : (m,) ndarray, optional
        Bound of the applied input (U); default +inf.
    """
    n, m, Nm, D, L1 = c.n, c.m, c.N_max, c.D, c.L1
    J0t = np.zeros((Nm, Nm * m, D))
    Cp = np.zeros((Nm, D, n))
    for N in range(1, Nm + 1):
        d = n + N * m
        U, s, Vt = np.linalg.svd(c.Phi[N][:, :d])
        Z = Vt[n:].T  # orthonormal basis of null(C_N); condense() already checked the rank
        L = np.linalg.cholesky(Z.T @ c.H[N - 1, :d, :d] @ Z)
        J0t[N - 1, : N * m, :d] = np.linalg.solve(L, Z.T)  # (Z L^{-T})'
        Cp[N - 1, :d, :] = Vt[:n].T @ np.diag(1.0 / s) @ U.T
    rows_s = np.zeros(L1, dtype=np.int64)
    rows_e = np.zeros(L1, dtype=np.int64)
    for k in range((Nm + 1) * n):
        rows_e[k] = min(n + (k // n) * m, D)
    for i in range(Nm * m):
        rows_s[c.voff + i] = n + i
        rows_e[c.voff + i] = n + i + 1
    rows_e[c.toff : c.dummy] = n
    lo, hi = np.array(c.lo_common), np.array(c.hi_common)
    lo[c.toff : c.dummy] = 0.0  # placeholder: E_H x - E_h online
    hi[c.toff : c.dummy] = np.inf
    crow, ncr = _row_lists(c, lo, hi)

    def f(a):
        return np.ascontiguousarray(a, dtype=float)

    EH, Eh = f(qp.E_H), f(qp.E_h).reshape(-1)
    ebox = tube_halfwidths(EH, Eh)
    v_lo, v_hi = f(qp.v_lo).reshape(m), f(qp.v_hi).reshape(m)
    vmax = np.tile(np.maximum(np.abs(v_lo), np.abs(v_hi)), Nm)
    reach = bool(np.all(np.isfinite(ebox)) and np.all(np.isfinite(vmax)))
    A = f(qp.A)
    backward = bool(np.linalg.cond(A) <= MAX_COND_A)
    Ai = np.linalg.inv(A) if backward else np.zeros_like(A)
    return AxisKernelData(
        G=f(c.G),
        Gx=f(c.Gx),
        Qe=f(c.Qe),
        P=f(c.P),
        J0t=J0t,
        Cp=Cp,
        Mv=f(c.Mv),
        lo=lo,
        hi=hi,
        EH=EH,
        Eh=Eh,
        Q=f(qp.Q),
        R=f(qp.R),
        ebox=ebox,
        vmax=vmax,
        A=A,
        B=f(qp.B),
        K=f(qp.K),
        Ai=Ai,
        AiB=Ai @ f(qp.B),
        u_max=np.full(m, np.inf) if u_max is None else f(u_max).reshape(m),
        z_lo=f(qp.z_lo).reshape(n),
        z_hi=f(qp.z_hi).reshape(n),
        v_lo=v_lo,
        v_hi=v_hi,
        rows_s=rows_s,
        rows_e=rows_e,
        crow=crow,
        ncr=ncr,
        n=n,
        m=m,
        p=EH.shape[0],
        D=D,
        L1=L1,
        toff=int(c.toff),
        reach=reach,
        backward=backward,
        qe=bool(c.has_qe),
        Qt=f(c.Qt),
        Nt=int(c.Nt) if c.has_qt else 0,
    )


@dataclass(frozen=True)
class PackedAxes:
    """The flat buffers of several axes and their header (see the module docstring).

    Attributes
    ----------
    hdr : (n_axes, HDR_LEN) int64
    F, IX : static float64 / int64 buffers (never written by the kernels).
    SF, SI : warm-start float64 / int64 buffers (mutated in place by the kernels).
    N_max, n_max, m_max, D_max : int
        Shared maximum horizon and the largest state, input and decision dimensions over the axes.
    """

    hdr: NDArray[np.int64]
    F: NDArray[np.float64]
    IX: NDArray[np.int64]
    SF: NDArray[np.float64]
    SI: NDArray[np.int64]
    N_max: int
    n_max: int
    m_max: int
    D_max: int

    def reset_warm_start(self, ticks: NDArray[np.int64] | None = None) -> None:
        """Cold start for every horizon of every axis: the warm-start state as :func:`pack_axes` made it
        (active sets, factors, certificates, stamps), so the next results are bit for bit those of fresh
        buffers. ``ticks`` (n_axes,): the per-axis call counters to restore (default 0, as packed); the
        path counters are kept."""
        for a in range(self.hdr.shape[0]):
            h = self.hdr[a]
            Nm, m, D = self.N_max, int(h[H_M]), int(h[H_D])
            size = Nm * Nm * m * D
            self.SF[h[O_JT] : h[O_JT] + size] = self.F[h[O_J0T] : h[O_J0T] + size]
            self.SF[h[O_RM] : h[O_RM] + Nm * (Nm * m) ** 2] = 0.0
            self.SF[h[O_CW] : h[O_CW] + Nm * int(h[H_NW])] = 0.0
            self.SF[h[O_CABS] : h[O_CABS] + Nm] = 0.0
            self.SI[h[O_W] : h[O_W] + Nm * Nm * m] = 0
            for col in (O_WQ, O_NUPD, O_COK, O_STAMP):
                self.SI[h[col] : h[col] + Nm] = 0
            self.SI[h[O_TICK]] = 0 if ticks is None else int(ticks[a])

    def ticks(self) -> NDArray[np.int64]:
        """(n_axes,) per-axis call counters of the kernels (a copy); warm starts use their differences."""
        return self.SI[self.hdr[:, O_TICK]].copy()

    def counts(self, a: int) -> NDArray[np.int64]:
        """The path counters of axis ``a`` (a view)."""
        o = int(self.hdr[a, O_CNT])
        return self.SI[o : o + N_COUNTS]

    def iters(self, a: int) -> int:
        """Cumulative dual iterations of axis ``a``."""
        return int(self.SI[self.hdr[a, O_ITER]])

    def nbytes(self) -> int:
        return int(self.hdr.nbytes + self.F.nbytes + self.IX.nbytes + self.SF.nbytes + self.SI.nbytes)


def pack_axes(axes: list[AxisKernelData], N_max: int) -> PackedAxes:
    """Concatenate the data of ``axes`` (all with the same N_max) into :class:`PackedAxes`."""
    hdr = np.zeros((len(axes), HDR_LEN), dtype=np.int64)
    fparts: list[NDArray] = []
    iparts: list[NDArray] = []
    sizes = {"F": 0, "IX": 0, "SF": 0, "SI": 0}
    sf_parts: list[NDArray] = []
    si_parts: list[NDArray] = []

    def put(parts, key, arr, col, row):
        flat = np.ascontiguousarray(arr).reshape(-1)
        row[col] = sizes[key]
        sizes[key] += flat.size
        parts.append(flat)

    for a, ax in enumerate(axes):
        row = hdr[a]
        nzm = N_max * ax.m
        nw = 1 + ax.p + 2 * ax.n
        row[[H_N, H_M, H_P, H_D, H_L1, H_CR, H_TOFF, H_NW, H_REACH, H_BACK, H_QE, H_NT]] = (
            ax.n,
            ax.m,
            ax.p,
            ax.D,
            ax.L1,
            ax.crow.shape[1],
            ax.toff,
            nw,
            int(ax.reach),
            int(ax.backward),
            int(ax.qe),
            int(ax.Nt),
        )
        for name, col in zip(_STATIC_F, _STATIC_F_COLS):
            put(fparts, "F", np.asarray(getattr(ax, name), dtype=np.float64), col, row)
        for name, col in zip(_STATIC_I, _STATIC_I_COLS):
            put(iparts, "IX", np.asarray(getattr(ax, name), dtype=np.int64), col, row)
        put(sf_parts, "SF", ax.J0t.copy(), O_JT, row)
        put(sf_parts, "SF", np.zeros((N_max, nzm, nzm)), O_RM, row)
        put(sf_parts, "SF", np.zeros((N_max, nw)), O_CW, row)
        put(sf_parts, "SF", np.zeros(N_max), O_CABS, row)
        put(si_parts, "SI", np.zeros((N_max, nzm), dtype=np.int64), O_W, row)
        for col in (O_WQ, O_NUPD, O_COK):
            put(si_parts, "SI", np.zeros(N_max, dtype=np.int64), col, row)
        put(si_parts, "SI", np.zeros(N_COUNTS, dtype=np.int64), O_CNT, row)
        put(si_parts, "SI", np.zeros(1, dtype=np.int64), O_ITER, row)
        put(si_parts, "SI", np.zeros(N_max, dtype=np.int64), O_STAMP, row)  # call at which h was last solved
        put(si_parts, "SI", np.zeros(1, dtype=np.int64), O_TICK, row)  # calls so far
    F = np.concatenate(fparts)
    IX = np.concatenate(iparts)
    return PackedAxes(
        hdr=hdr,
        F=F,
        IX=IX,
        SF=np.concatenate(sf_parts),
        SI=np.concatenate(si_parts),
        N_max=int(N_max),
        n_max=max(ax.n for ax in axes),
        m_max=max(ax.m for ax in axes),
        D_max=max(ax.D for ax in axes),
    )
