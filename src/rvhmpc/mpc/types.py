"""Problem data and result types shared by every per-horizon solver (reference and fast).

The per-horizon nominal problem of one axis, eq. (6)-(7) of the paper, for horizon N:

    min_{z_0..z_N, v_0..v_{N-1}}  sum_{j=0}^{N} ||z_j - r_j||_Q^2 + sum_{j=0}^{N-1} ||v_j||_R^2
                                  + ||x - z_0||_{Q_e}^2                      (tube offset, Q_e = w Q)
    s.t.  H_E (x - z_0) <= h_E                     (x in z_0 + E, eq. 7b)
          z_{j+1} = A z_j + B v_j,   j = 0..N-1     (nominal dynamics)
          z_lo <= z_j <= z_hi,        j = 0..N-1     (z_j in X - E)
          v_lo <= v_j <= v_hi,        j = 0..N-1     (v_j in U - K E)
          z_N = r_N                                  (terminal equality, eq. 7f)

where r_j = r(k + j) is the caller's reference sequence. Bounds may be +-inf. The cost J reported by a
solver is the QP's objective above -- including the tube-offset term -- without the gamma * N term, which
the horizon search adds (eq. 13 picks N on it).

**Tube offset.** Eq. (7b) lets the nominal start z_0 lie anywhere with x in z_0 + E. Without the last
term (Q_e = 0, the paper's cost) the optimiser uses that freedom: it moves z_0 up to the tube's width
from x towards the reference, which lowers the nominal cost, and the real state then lags the plan by up
to the tube's width at the target. The term ||x - z_0||_{Q_e}^2 with Q_e = w Q (``mpc.tube_offset_weight``
= w >= 0) prices that offset. It changes only the cost: the constraints, the tube and the terminal
equality are untouched, so the feasible set of every horizon, recursive feasibility (Proposition 1) and
every infeasibility proof are exactly the paper's. w = 0 is the paper's problem (bit for bit).

**Terminal-phase weight.** A weight Q_t on the last N_t stages before the terminal one,

    sum_{j = max(0, N - N_t)}^{N-1} ||z_j - r_j||_{Q_t}^2        (added to the cost of horizon N),

makes the plan converge over its final N_t steps rather than at the terminal step alone. For the UAV
(``mpc.terminal_tilt_weight``, ``mpc.terminal_tilt_steps``) Q_t weights the tilt states: the thrust axis
meets the deck normal a few steps before the plan ends, where the first foot touches a tilted deck.
Like the tube-offset term it changes only the cost (Proposition 1 untouched); Q_t = 0 or N_t = 0 is the
paper's problem (bit for bit).

**Approach slope (time-to-go offset).** A solver may be given a slope s (same shape as r); horizon N is
then solved against the stage reference

    r^N_j = r_j + (N - j) s_j,   j = 0..N        (r^N_N = r_N: the terminal equality is unchanged)

and J_N is evaluated against r^N. With s_j = |v_land| dt n_j on the position components, the reference of
a landing approaches the deck along its normal n_j at the landing speed, so the plan stays above the deck
until its final step. Only the cost depends on s; the constraints and the terminal equality do not, so
the feasible set of every horizon -- and Proposition 1 -- are unchanged. s = 0 is the paper's problem.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from rvhmpc.tube.design import AxisTube

__all__ = ["AxisQP", "HorizonSolution", "HorizonSolver", "check_slope", "stage_reference"]


@dataclass(frozen=True)
class AxisQP:
    """Everything the online problem of one axis needs; built once from a tube.

    Attributes
    ----------
    name : str
    A : (n, n) ndarray
    B : (n, m) ndarray
    K : (m, n) ndarray
        Tube feedback, u = v + K (x - z).
    E_H, E_h : (p, n), (p,) ndarray
        Tube cross-section E = {e : E_H e <= E_h}.
    z_lo, z_hi : (n,) ndarray
        Tightened state box X - E (entries may be -inf/+inf).
    v_lo, v_hi : (m,) ndarray
        Tightened input box U - K E.
    Q : (n, n) ndarray
    R : (m, m) ndarray
    N_max : int
    Qe : (n, n) ndarray, optional
        Weight of the tube offset ||x - z_0||^2_{Qe} (module docstring): symmetric positive
        semi-definite; None (the default) is stored as zeros, the paper's cost.
    Qt : (n, n) ndarray, optional
        Terminal-phase weight on stages max(0, N - Nt) .. N - 1 (module docstring): symmetric positive
        semi-definite; None (the default) is stored as zeros.
    Nt : int
        Number of stages the terminal-phase weight covers (0 = none).
    """

    name: str
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    K: NDArray[np.float64]
    E_H: NDArray[np.float64]
    E_h: NDArray[np.float64]
    z_lo: NDArray[np.float64]
    z_hi: NDArray[np.float64]
    v_lo: NDArray[np.float64]
    v_hi: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    N_max: int
    Qe: NDArray[np.float64] | None = None
    Qt: NDArray[np.float64] | None = None
    Nt: int = 0

    def __post_init__(self) -> None:
        n = np.shape(self.A)[0]
        object.__setattr__(self, "Qe", _psd_weight(self.Qe, n, "Qe", "tube-offset", self.name))
        object.__setattr__(self, "Qt", _psd_weight(self.Qt, n, "Qt", "terminal-phase", self.name))
        if int(self.Nt) != self.Nt or self.Nt < 0:
            raise ValueError(f"Nt: terminal-phase steps of axis {self.name!r} must be an integer >= 0")
        object.__setattr__(self, "Nt", int(self.Nt))

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    @property
    def has_terminal_phase(self) -> bool:
        """True when the terminal-phase weight is present (Qt != 0 and Nt > 0)."""
        return bool(self.Nt > 0 and np.any(self.Qt != 0.0))

    def stage_weight(self, N: int, j: int) -> NDArray[np.float64]:
        """The weight of stage j of horizon N: Q, plus Qt on the terminal phase (module docstring)."""
        return self.Q + self.Qt if self.has_terminal_phase and N - self.Nt <= j < N else self.Q

    @property
    def has_tube_offset(self) -> bool:
        """True when the tube-offset term ||x - z_0||^2_{Qe} is present (Qe != 0)."""
        return bool(np.any(self.Qe != 0.0))

    @classmethod
    def from_tube(
        cls,
        tube: AxisTube,
        N_max: int,
        tube_offset_weight: float = 0.0,
        terminal_weight: NDArray[np.float64] | None = None,
        terminal_steps: int = 0,
    ) -> AxisQP:
        """The online problem data of eq. (7) for one axis of a certified tube.

        Parameters
        ----------
        tube : AxisTube
        N_max : int
        tube_offset_weight : float
            w >= 0 of the tube-offset weight Qe = w Q (module docstring); 0 = the paper's cost.
        terminal_weight : (n, n) ndarray, optional
            The terminal-phase weight Qt (module docstring); None = none.
        terminal_steps : int
            Nt, the stages it covers.

        Raises
        ------
        ValueError
            Naming ``tube_offset_weight`` if it is negative or not finite.
        """
        w = float(tube_offset_weight)
        if not (math.isfinite(w) and w >= 0.0):
            raise ValueError(
                f"tube_offset_weight: must be a finite number >= 0 (0 = the paper's cost), got {w}"
            )
        return cls(
            name=tube.axis,
            A=tube.A,
            B=tube.B,
            K=tube.K,
            E_H=np.asarray(tube.E.A),
            E_h=np.asarray(tube.E.b),
            z_lo=tube.z_lo,
            z_hi=tube.z_hi,
            v_lo=tube.v_lo,
            v_hi=tube.v_hi,
            Q=tube.Q,
            R=tube.R,
            N_max=int(N_max),
            Qe=w * np.asarray(tube.Q, dtype=float),
            Qt=terminal_weight,
            Nt=int(terminal_steps),
        )


def _psd_weight(W, n: int, field: str, what: str, axis: str) -> NDArray[np.float64]:
    """``W`` checked as a symmetric positive semi-definite (n, n) weight; None -> zeros."""
    if W is None:
        return np.zeros((n, n))
    W = np.array(W, dtype=float)
    if W.shape != (n, n):
        raise ValueError(f"{field}: expected shape ({n}, {n}) for axis {axis!r}, got {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ValueError(f"{field}: {what} weight of axis {axis!r} contains NaN or inf")
    scale = 1e-12 * max(1.0, float(np.max(np.abs(W), initial=0.0)))
    if np.max(np.abs(W - W.T), initial=0.0) > scale:
        raise ValueError(f"{field}: {what} weight of axis {axis!r} must be symmetric")
    if n and np.linalg.eigvalsh(W)[0] < -scale:
        raise ValueError(f"{field}: {what} weight of axis {axis!r} must be positive semi-definite")
    return W


@dataclass(frozen=True)
class HorizonSolution:
    """Solution of the per-horizon problem for one axis and one N.

    Attributes
    ----------
    N : int
    feasible : bool
    cost : float
        J of eq. (6) without gamma N, including the tube-offset term (module docstring); ``inf`` when
        infeasible.
    z : (N+1, n) ndarray or None
        Nominal states; None when infeasible.
    v : (N, m) ndarray or None
        Nominal inputs; None when infeasible.
    status : str
        Solver status text ("optimal", "infeasible", "unconstrained-optimal", ...).
    solve_time : float  [s]
    """

    N: int
    feasible: bool
    cost: float
    z: NDArray[np.float64] | None
    v: NDArray[np.float64] | None
    status: str
    solve_time: float = 0.0


class HorizonSolver(Protocol):
    """Solves the per-horizon problem of one axis for several horizons at one time step."""

    qp: AxisQP

    def solve(
        self, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int], slope=None
    ) -> list[HorizonSolution]:
        """Solve for every N in ``horizons``.

        A solver without the ``slope`` parameter is still accepted by the controller as long as no slope
        is passed to :meth:`rvhmpc.mpc.vhmpc.RobustVHMPC.step`.

        Parameters
        ----------
        x : (n,) ndarray
            Measured state x(k).
        r : (N_max + 1, n) ndarray
            Reference r(k), ..., r(k + N_max); row j is r(k + j).
        horizons : sequence of int
            Candidate horizons, each in [1, N_max].
        slope : (N_max + 1, n) ndarray, optional
            Approach slope s (module docstring); None = zeros.
        """
        ...


def check_slope(slope, N_max: int, n: int, axis: str) -> NDArray[np.float64]:
    """The slope as a float (N_max + 1, n) array (longer arrays are cut); ValueError naming ``slope``."""
    s = np.asarray(slope, dtype=float)
    if s.ndim != 2 or s.shape[1] != n or s.shape[0] < N_max + 1:
        raise ValueError(
            f"slope: expected shape (N_max + 1, n) = ({N_max + 1}, {n}) for axis {axis!r} (the shape of r), "
            f"got {s.shape}"
        )
    return s[: N_max + 1]


def stage_reference(r: NDArray[np.float64], slope: NDArray[np.float64] | None, N: int) -> NDArray[np.float64]:
    """r^N_j = r_j + (N - j) s_j for j = 0..N: the (N + 1, n) stage reference of horizon N."""
    if slope is None:
        return r[: N + 1]
    w = (N - np.arange(N + 1, dtype=float))[:, None]
    return r[: N + 1] + w * slope[: N + 1]
