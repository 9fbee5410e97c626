"""Linear time-invariant models: continuous and discrete systems, ZOH, discrete LQR.

Eq. (1) of the paper: x+ = A x + B u + w; the tube gain K of eq. (3) is the discrete LQR gain with the
paper's Q_i, R_i (Sec. V). Sign convention: u = K x (K already carries the minus sign).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

__all__ = ["ContinuousLTI", "DiscreteLTI", "dlqr", "zoh", "disturbance_map"]

#: Largest spectral radius of A + BK accepted as Schur stable.
SCHUR_MARGIN = 1.0 - 1e-9


def _matrix(value: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.array(value, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ValueError(f"{name}: expected a 2-D matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or inf")
    arr.setflags(write=False)
    return arr


def _check_pair(A: NDArray[np.float64], B: NDArray[np.float64]) -> None:
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"A: must be square, got shape {A.shape}")
    if B.shape[0] != A.shape[0]:
        raise ValueError(f"B: must have {A.shape[0]} rows (as A), got shape {B.shape}")


@dataclass(frozen=True)
class ContinuousLTI:
    """x_dot = A x + B u.

    Attributes
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "A", _matrix(self.A, "A"))
        object.__setattr__(self, "B", _matrix(self.B, "B"))
        _check_pair(self.A, self.B)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    def discretize(self, dt: float) -> DiscreteLTI:
        """Zero-order-hold discretisation, see :func:`zoh`."""
        Ad, Bd = zoh(self.A, self.B, dt)
        return DiscreteLTI(Ad, Bd, dt)


@dataclass(frozen=True)
class DiscreteLTI:
    """x+ = A x + B u (+ w), sampled with period ``dt`` [s]."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    dt: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "A", _matrix(self.A, "A"))
        object.__setattr__(self, "B", _matrix(self.B, "B"))
        _check_pair(self.A, self.B)
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise ValueError("dt: must be a positive finite sampling period")

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    def step(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None) -> NDArray[np.float64]:
        """One step of eq. (1)."""
        xn = self.A @ np.asarray(x, float) + self.B @ np.atleast_1d(np.asarray(u, float))
        return xn if w is None else xn + np.asarray(w, float)


def zoh(A: ArrayLike, B: ArrayLike, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretisation.

    exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]], so Ad = e^{A dt}, Bd = int_0^dt e^{A s} ds B.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    dt : float  [s]

    Returns
    -------
    Ad : (n, n) ndarray
    Bd : (n, m) ndarray
    """
    A = _matrix(A, "A")
    B = _matrix(B, "B")
    _check_pair(A, B)
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError("dt: must be a positive finite sampling period")
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    Phi = scipy.linalg.expm(M * dt)
    return Phi[:n, :n].copy(), Phi[:n, n:].copy()


def disturbance_map(A: ArrayLike, dt: float, mode: str) -> NDArray[np.float64]:
    """Matrix G with w_d = G w mapping a disturbance bound into the discrete model x+ = Ax + Bu + w_d.

    Parameters
    ----------
    A : (n, n) array_like
        Continuous-time state matrix.
    dt : float  [s]
    mode : {"zoh", "euler", "discrete"}
        "zoh": w is a continuous-time rate held constant over the step, G = int_0^dt e^{A s} ds;
        "euler": G = dt I; "discrete": w is already a per-step bound, G = I.
    """
    A = _matrix(A, "A")
    n = A.shape[0]
    if mode == "zoh":
        _, G = zoh(A, np.eye(n), dt)
        return G
    if mode == "euler":
        return dt * np.eye(n)
    if mode == "discrete":
        return np.eye(n)
    raise ValueError(f"mode: must be 'zoh', 'euler' or 'discrete', got {mode!r}")


def dlqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Discrete LQR: the gain K (u = K x) and the Riccati solution P.

    P solves P = A'PA - A'PB (R + B'PB)^{-1} B'PA + Q and K = -(R + B'PB)^{-1} B'PA.

    Raises
    ------
    ValueError
        On shapes that do not match, a Q that is not positive semidefinite, an R that is not positive
        definite, or when A + BK is not Schur stable (e.g. (A, B) not stabilisable).
    """
    A = _matrix(A, "A")
    B = _matrix(B, "B")
    _check_pair(A, B)
    n, m = B.shape
    Q = _matrix(np.atleast_2d(Q), "Q")
    R = _matrix(np.atleast_2d(R), "R")
    if Q.shape != (n, n):
        raise ValueError(f"Q: expected shape {(n, n)}, got {Q.shape}")
    if R.shape != (m, m):
        raise ValueError(f"R: expected shape {(m, m)}, got {R.shape}")
    if np.min(np.linalg.eigvalsh(0.5 * (Q + Q.T))) < -1e-12:
        raise ValueError("Q: must be symmetric positive semidefinite")
    if np.min(np.linalg.eigvalsh(0.5 * (R + R.T))) <= 0:
        raise ValueError("R: must be symmetric positive definite")
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(
            f"(A, B): no stabilising Riccati solution ({exc}); is (A, B) stabilisable?"
        ) from None
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    rho = max(abs(np.linalg.eigvals(A + B @ K)))
    if rho >= SCHUR_MARGIN:
        raise ValueError(f"A + BK: not Schur stable (spectral radius {rho:.6f})")
    return K, P
