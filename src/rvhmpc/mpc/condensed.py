"""Offline condensed data of the per-horizon problem (eq. 6-7) for every horizon N = 1..N_max of one axis.

Eliminating the nominal dynamics leaves the decision vector

    y = [z_0 (n), v_0 (m), ..., v_{N-1} (m)],        d_N = n + N m <= D = n + N_max m,

with z_j = A^j z_0 + sum_{i<j} A^{j-1-i} B v_i = Phi_j y. Every horizon shares the stage maps Phi_j
(zero-padded to D columns: Phi_j never touches v_i for i >= j), so all horizons live in one padded
space R^D and the online layer can stack them. Per horizon N:

* cost  sum_{j<=N} ||Phi_j y - r_j||_{Q_j}^2 + sum_{i<N} ||v_i||_R^2 + ||x - z_0||_Qe^2
  = 1/2 y' H_N y + f_N(r, x)' y + c_N(r, x), with Q_j = Q + Qt on the terminal phase
  max(0, N - Nt) <= j < N and Q elsewhere (:meth:`rvhmpc.mpc.types.AxisQP.stage_weight`),
  H_N = 2 (sum_{j<=N} Phi_j' Q_j Phi_j + blkdiag(Qe, R, ..., R)) and
  f_N = -2 sum_{j<=N} Phi_j' Q_j r_j - 2 [Qe x; 0] (the tube-offset and terminal-phase terms of
  :mod:`rvhmpc.mpc.types`; Qe = 0 and Qt = 0 are the paper's cost and leave every array below bit for bit
  as without the terms);
* terminal equality C_N y = r_N with C_N = Phi_N;
* the equality-constrained optimum (the KKT system [H_N, C_N'; C_N, 0] solved once, offline) is the
  affine map y0_N = -P_N f_N + T_N r_N = G_N r_flat + Gx_N x, with the projected inverse Hessian
  P_N = Z (Z' H_N Z)^{-1} Z' (Z an orthonormal basis of null(C_N)), T_N = (I - P_N H_N) C_N^+ and
  Gx_N = 2 P_N [Qe; 0] (zero when Qe = 0).

The inequality rows are collected in one "value vector" shared by all horizons,

    vals(y) = Mv y = [z_0, ..., z_{N_max} (stage-major), v_0, ..., v_{N_max-1}, E_H z_0, 0]   (L1 rows),

whose last entry is a dummy (always 0) used as padding. Horizon N bounds z_j for j < N by [z_lo, z_hi],
v_i for i < N by [v_lo, v_hi], and E_H z_0 >= E_H x - E_h (eq. 7b, the only x-dependent bound); every other
entry is unbounded for that horizon.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from rvhmpc.mpc.types import AxisQP

__all__ = ["CondensedAxis", "condense"]

#: Largest accepted condition number of the reduced Hessian Z' H_N Z (beyond it the offline maps lose
#: too many digits for the 1e-9 online verification).
MAX_REDUCED_HESSIAN_COND = 1e12
#: Relative singular-value cut below which the terminal map C_N = Phi_N is deemed rank deficient.
TERMINAL_RANK_TOL = 1e-10


@dataclass(frozen=True)
class CondensedAxis:
    """Condensed matrices of one axis for all horizons; built once by :func:`condense`.

    Horizon N is stored at index ``N - 1`` of every stacked array. All arrays are read-only.

    Attributes
    ----------
    n, m, N_max, p : int
        State, input, maximum horizon and tube-facet counts.
    D : int
        Padded decision dimension n + N_max m.
    Phi : (N_max+1, n, D) ndarray
        Stage maps, z_j = Phi[j] @ y.
    PhiQ : (D, (N_max+1) n) ndarray
        [Phi_0' Q, ..., Phi_{N_max}' Q]; f_N = -2 PhiQ[:, :(N+1) n] @ r_flat[:(N+1) n].
    H : (N_max, D, D) ndarray
        Cost Hessians H_N, zero outside the leading (d_N, d_N) block.
    P : (N_max, D, D) ndarray
        Projected inverse Hessians (zero-padded).
    T : (N_max, D, n) ndarray
        Terminal maps of the equality-constrained optimum (zero-padded).
    G : (N_max, D, (N_max+1) n) ndarray
        Reference part of the equality-constrained optimum, y0_N = G[N-1] @ r_flat + Gx[N-1] @ x.
    Gx : (N_max, D, n) ndarray
        State part of y0_N (tube-offset term; zero when Qe = 0).
    Qe : (n, n) ndarray
        Tube-offset weight (:class:`rvhmpc.mpc.types.AxisQP`); ``has_qe``: bool, Qe != 0.
    Qt : (n, n) ndarray
        Terminal-phase weight on the stages max(0, N - Nt) .. N - 1 (zero: none); ``Nt``: int.
    Mv : (L1, D) ndarray
        Value-vector map (see module docstring); last row zero.
    MvT : (D, L1) ndarray
        C-contiguous transpose of ``Mv``.
    lo, hi : (N_max, L1) ndarray
        Per-horizon bounds on the value vector; the tube entries of ``lo`` are NaN placeholders that the
        solver overwrites with E_H x - E_h on every call. Dummy entry: -inf / +inf.
    lo_common, hi_common : (L1,) ndarray
        The same bounds without horizon masking (the bound a row has whenever it exists); dummy entry 0.
    voff, toff, dummy : int
        Offsets of v_0 and of E_H z_0 in the value vector, and the dummy index L1 - 1.
    """

    n: int
    m: int
    N_max: int
    p: int
    D: int
    Phi: NDArray[np.float64]
    PhiQ: NDArray[np.float64]
    H: NDArray[np.float64]
    P: NDArray[np.float64]
    T: NDArray[np.float64]
    G: NDArray[np.float64]
    Gx: NDArray[np.float64]
    Qe: NDArray[np.float64]
    Mv: NDArray[np.float64]
    MvT: NDArray[np.float64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    lo_common: NDArray[np.float64]
    hi_common: NDArray[np.float64]
    voff: int
    toff: int
    dummy: int
    has_qe: bool
    Qt: NDArray[np.float64]
    Nt: int

    @property
    def has_qt(self) -> bool:
        """The terminal-phase weight is present (Qt != 0 and Nt > 0)."""
        return bool(self.Nt > 0 and np.any(self.Qt != 0.0))

    def phiq(self, N: int) -> NDArray[np.float64]:
        """[Phi_0' Q_0, ..., Phi_N' Q_N] of horizon N, (D, (N+1) n).

        f_N = -2 phiq(N) @ r_flat - 2 [Qe x; 0]."""
        out = self.PhiQ[:, : (N + 1) * self.n]
        if not self.has_qt:
            return out
        return out + _terminal_phase(self.Phi, self.Qt, self.Nt, N, self.D, self.n)[1]

    @property
    def L1(self) -> int:
        """Length of the value vector (including the dummy entry)."""
        return self.Mv.shape[0]

    def d(self, N: int) -> int:
        """Number of decision variables n + N m of horizon ``N``."""
        return self.n + N * self.m

    def nbytes(self) -> int:
        """Bytes held by the stacked arrays."""
        return int(
            sum(
                a.nbytes
                for a in (self.Phi, self.PhiQ, self.H, self.P, self.T, self.G, self.Gx, self.Mv, self.MvT)
                + (self.lo, self.hi, self.lo_common, self.hi_common)
            )
        )


def _stage_maps(A: NDArray[np.float64], B: NDArray[np.float64], N_max: int) -> NDArray[np.float64]:
    """Phi_j, j = 0..N_max, with z_j = Phi_j y; shape (N_max+1, n, n + N_max m)."""
    n, m = B.shape
    D = n + N_max * m
    Phi = np.zeros((N_max + 1, n, D))
    Phi[0, :, :n] = np.eye(n)
    for j in range(N_max):
        Phi[j + 1] = A @ Phi[j]
        Phi[j + 1, :, n + j * m : n + (j + 1) * m] += B
    return Phi


def _equality_maps(
    Hn: NDArray[np.float64], C: NDArray[np.float64], N: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(P, T) of min 1/2 y'Hy + f'y s.t. C y = b: y* = -P f + T b, by the null-space method.

    Raises
    ------
    ValueError
        If C is rank deficient (the terminal state is not reachable in every direction) or the reduced
        Hessian is too ill-conditioned.
    """
    n = C.shape[0]
    U, s, Vt = np.linalg.svd(C)
    if s[-1] <= TERMINAL_RANK_TOL * max(s[0], 1.0):
        raise ValueError(
            f"horizon N={N}: terminal map Phi_N has rank < n (singular value {s[-1]:.3g}); the terminal "
            "equality z_N = r_N cannot be imposed in every direction"
        )
    Z = Vt[n:].T  # (d, d - n) orthonormal null-space basis
    Hr = Z.T @ Hn @ Z
    cond = np.linalg.cond(Hr)
    if cond > MAX_REDUCED_HESSIAN_COND:
        raise ValueError(
            f"horizon N={N}: reduced Hessian condition number {cond:.3g} exceeds "
            f"{MAX_REDUCED_HESSIAN_COND:g} (ill-scaled Q, R, or a tube-offset weight Qe = w Q too large: "
            "lower mpc.tube_offset_weight)"
        )
    cho = sla.cho_factor(Hr)
    P = Z @ sla.cho_solve(cho, Z.T)
    P = 0.5 * (P + P.T)
    Cpinv = Vt[:n].T @ np.diag(1.0 / s) @ U.T  # (d, n), C @ Cpinv = I
    T = Cpinv - P @ (Hn @ Cpinv)
    return P, T


def _bounds(qp: AxisQP, n: int, m: int, N_max: int, voff: int, toff: int, dummy: int) -> tuple:
    """Common and per-horizon bounds of the value vector (module docstring): (lo_c, hi_c, lo, hi)."""
    z_lo = np.asarray(qp.z_lo, dtype=float).reshape(n)
    z_hi = np.asarray(qp.z_hi, dtype=float).reshape(n)
    v_lo = np.asarray(qp.v_lo, dtype=float).reshape(m)
    v_hi = np.asarray(qp.v_hi, dtype=float).reshape(m)
    if np.any(z_lo > z_hi) or np.any(v_lo > v_hi):
        raise ValueError("qp: a lower bound exceeds its upper bound (z_lo > z_hi or v_lo > v_hi)")
    nr = (N_max + 1) * n
    L1 = dummy + 1
    lo_c = np.full(L1, -np.inf)
    hi_c = np.full(L1, np.inf)
    lo_c[:nr] = np.tile(z_lo, N_max + 1)
    hi_c[:nr] = np.tile(z_hi, N_max + 1)
    lo_c[voff:toff] = np.tile(v_lo, N_max)
    hi_c[voff:toff] = np.tile(v_hi, N_max)
    lo_c[toff:dummy] = np.nan  # E_H x - E_h, set online
    lo_c[dummy] = hi_c[dummy] = 0.0
    lo = np.full((N_max, L1), -np.inf)
    hi = np.full((N_max, L1), np.inf)
    for N in range(1, N_max + 1):
        lo[N - 1, : N * n] = lo_c[: N * n]
        hi[N - 1, : N * n] = hi_c[: N * n]
        lo[N - 1, voff : voff + N * m] = lo_c[voff : voff + N * m]
        hi[N - 1, voff : voff + N * m] = hi_c[voff : voff + N * m]
        lo[N - 1, toff:dummy] = np.nan
    return lo_c, hi_c, lo, hi


def _terminal_phase(Phi, Qt, Nt: int, N: int, d: int, n: int) -> tuple:
    """The terminal phase's share of H_N / 2, sum_{N-Nt<=j<N} Phi_j' Qt Phi_j (d, d), and of
    [Phi_0' Q_0, ..., Phi_N' Q_N], Phi_j' Qt in the blocks j of the phase (d, (N+1) n); None without it."""
    if not Nt:
        return None, None
    dH = np.zeros((d, d))
    dPhiQ = np.zeros((d, (N + 1) * n))
    for j in range(max(0, N - Nt), N):
        dH += (Phi[j].T @ Qt @ Phi[j])[:d, :d]
        dPhiQ[:, j * n : (j + 1) * n] = (Phi[j].T @ Qt)[:d]
    return dH, dPhiQ


def _value_map(Phi, E_H, n: int, m: int, N_max: int) -> tuple:
    """Offsets (voff, toff, dummy) and the value-vector map Mv of the module docstring."""
    D, nr = Phi.shape[2], (N_max + 1) * n
    voff = nr
    toff = voff + N_max * m
    dummy = toff + E_H.shape[0]
    Mv = np.zeros((dummy + 1, D))
    Mv[:nr] = Phi.reshape(nr, D)
    Mv[voff:toff, n:] = np.eye(N_max * m)
    Mv[toff:dummy] = E_H @ Phi[0]
    return voff, toff, dummy, Mv


# shape: long because the condensing of eq. (6-7) for all horizons is one recursion
def condense(qp: AxisQP) -> CondensedAxis:
    """Build the condensed data of every horizon of ``qp`` (offline; O(N_max^4) flops, a few ms).

    Parameters
    ----------
    qp : AxisQP

    Returns
    -------
    CondensedAxis

    Raises
    ------
    ValueError
        If a terminal map is rank deficient or Q, R are not positive definite.
    """
    A = np.asarray(qp.A, dtype=float)
    B = np.asarray(qp.B, dtype=float)
    Q = np.asarray(qp.Q, dtype=float)
    R = np.asarray(qp.R, dtype=float)
    n, m = B.shape
    N_max = int(qp.N_max)
    E_H = np.asarray(qp.E_H, dtype=float)
    p = E_H.shape[0]
    for name, M in (("Q", Q), ("R", R)):
        if np.linalg.eigvalsh(0.5 * (M + M.T))[0] <= 0.0:
            raise ValueError(f"qp.{name}: must be positive definite")
    D = n + N_max * m
    Phi = _stage_maps(A, B, N_max)

    PhiQ = np.concatenate([Phi[j].T @ Q for j in range(N_max + 1)], axis=1)  # (D, (N_max+1) n)
    nr = (N_max + 1) * n
    Qe = np.asarray(qp.Qe, dtype=float)
    has_qe = bool(np.any(Qe != 0.0))
    Qt = np.asarray(qp.Qt, dtype=float)
    Nt = int(qp.Nt) if qp.has_terminal_phase else 0
    Hs = np.zeros((N_max, D, D))
    Ps = np.zeros((N_max, D, D))
    Ts = np.zeros((N_max, D, n))
    Gs = np.zeros((N_max, D, nr))
    Gx = np.zeros((N_max, D, n))
    Hcum = Phi[0].T @ Q @ Phi[0]
    for N in range(1, N_max + 1):
        Hcum = Hcum + Phi[N].T @ Q @ Phi[N]
        d = n + N * m
        Hn = 2.0 * Hcum[:d, :d].copy()
        for i in range(N):
            sl = slice(n + i * m, n + (i + 1) * m)
            Hn[sl, sl] += 2.0 * R
        if has_qe:  # + ||x - z_0||_Qe^2: 2 Qe on the z_0 block (skipped when Qe = 0: bit for bit the paper's)
            Hn[:n, :n] += 2.0 * Qe
        dH, dPhiQ = _terminal_phase(Phi, Qt, Nt, N, d, n)  # (skipped without it: bit for bit the paper's)
        if Nt:
            Hn += 2.0 * dH
        Hn = 0.5 * (Hn + Hn.T)
        P, T = _equality_maps(Hn, Phi[N][:, :d], N)
        Hs[N - 1, :d, :d] = Hn
        Ps[N - 1, :d, :d] = P
        Ts[N - 1, :d, :] = T
        PhiQ_N = PhiQ[:d, : (N + 1) * n] + dPhiQ if Nt else PhiQ[:d, : (N + 1) * n]
        Gs[N - 1, :d, : (N + 1) * n] = 2.0 * P @ PhiQ_N
        Gs[N - 1, :d, N * n : (N + 1) * n] += T
        if has_qe:  # f_N gains -2 [Qe x; 0], so y0_N gains 2 P_N [Qe; 0] x
            Gx[N - 1, :d, :] = 2.0 * P[:, :n] @ Qe

    voff, toff, dummy, Mv = _value_map(Phi, E_H, n, m, N_max)

    lo_c, hi_c, lo, hi = _bounds(qp, n, m, N_max, voff, toff, dummy)

    arrays = {
        "Phi": Phi,
        "PhiQ": PhiQ,
        "H": Hs,
        "P": Ps,
        "T": Ts,
        "G": Gs,
        "Gx": Gx,
        "Qe": Qe.copy(),
        "Mv": Mv,
        "MvT": np.ascontiguousarray(Mv.T),
        "lo": lo,
        "hi": hi,
        "lo_common": lo_c,
        "hi_common": hi_c,
    }
    for a in arrays.values():
        a.setflags(write=False)
    return CondensedAxis(
        n=n,
        m=m,
        N_max=N_max,
        p=p,
        D=D,
        voff=voff,
        toff=toff,
        dummy=dummy,
        has_qe=has_qe,
        Qt=Qt.copy(),
        Nt=Nt,
        **arrays,
    )
