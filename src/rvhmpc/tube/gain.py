"""A tube feedback that shrinks the tube: K and an invariant ellipsoid found jointly (min-tube gain).

``tube.gain = "min-tube"``. The LQR gain of Sec. V is tuned for the nominal plan, not for the tube: on
the default x axis it leaves E +-0.42 m wide in position while K E uses under a tenth of the tilt-rate
bound. Here K is chosen for the tube. With X = P^{-1} and Y = K X (Kothare et al. 1996), the
S-procedure condition of :mod:`rvhmpc.tube.ellipsoid` for e+ = (A + B K) e + w, w in W, becomes

    [[lam X, 0, (A X + B Y)'], [0, 1 - lam, w'], [A X + B Y, w, X]] >= 0     for every vertex w of W,

linear in (X, Y) for a fixed lam in (0, 1), and max_{e in S(P)} |K_i e| = sqrt(Y_i X^{-1} Y_i') <= c_i is

    [[c_i^2, Y_i], [Y_i', X]] >= 0 .

We minimise X[0, 0] (the squared half-width of S(P) in position; a 1e-3 trace term keeps the other
states from growing without need) for c = ``tube.input_share`` x u_max, line-searching lam on a grid,
and read off K = Y X^{-1}. The polytope E is then designed from this K exactly as for the LQR gain (the
same normals, Trodden's one-step LP and RPI certificate, :func:`rvhmpc.tube.design.design_rpi_set`).
E is not S(P) (it is the LP's RPI polytope in the ellipsoid's normals), so the share is checked on E
itself and, if E's K E exceeds it, the LMI is re-solved with the bound c scaled down by the excess
(:data:`SHARE_ITERATIONS` times at most): the tube returned keeps |K E| <= share x u_max.

The trade-off: a smaller E in position (and so a tighter guaranteed touchdown and a larger X - E) is
bought with tube feedback: U - K E keeps only (1 - share) of the input bound for the nominal plan, and
the faster K reacts harder to measurement noise. At share -> 0 the gain vanishes (no tube feedback,
the tube of an open-loop marginally stable axis is unbounded); at share -> 1 the nominal plan has no
input left.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["MinTubeGain", "min_tube_gain"]

log = logging.getLogger(__name__)

#: Grid of the S-procedure multiplier lam in (0, 1).
LAMBDA_GRID = np.linspace(0.10, 0.995, 24)
#: Weight of trace(X) beside X[0, 0] in the objective (regularisation).
TRACE_WEIGHT = 1e-3
#: Re-solves of the LMI with a smaller input bound when E's K E exceeds the share.
SHARE_ITERATIONS = 8
#: Lower bound on the eigenvalues of the scaled X.
MIN_EIG = 1e-8


@dataclass(frozen=True)
class MinTubeGain:
    """The gain and ellipsoid of the min-tube LMI.

    Attributes
    ----------
    K : (m, n) ndarray
        u = v + K (x - z).
    P : (n, n) ndarray
        The invariant ellipsoid S(P) = {e : e' P e <= 1} of (A + B K, W).
    lam : float
        The S-procedure multiplier of the best solution.
    input_bound : (m,) ndarray
        The bound c on max_{e in S(P)} |K_i e| the LMI was solved for.
    """

    K: NDArray[np.float64]
    P: NDArray[np.float64]
    lam: float
    input_bound: NDArray[np.float64]


def min_tube_gain(
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    w_vertices: NDArray[np.float64],
    input_bound: NDArray[np.float64],
) -> MinTubeGain:
    """K and S(P) minimising S(P)'s position extent with |K e| <= input_bound on S(P) (module docstring).

    Parameters
    ----------
    A, B : (n, n), (n, m) ndarray
        Discrete model; state 0 is the position.
    w_vertices : (v, n) ndarray
        Vertices of the discrete disturbance set W (not all zero).
    input_bound : (m,) ndarray
        c_i > 0, the bound on |K_i e| over the ellipsoid  [units of u].

    Raises
    ------
    ValueError
        When W is {0} or a bound is not positive and finite.
    RuntimeError
        When the LMI is infeasible for every lam on the grid (the input bound is too small to stabilise
        the axis against W).
    """
    import cvxpy as cp

    A, B = np.asarray(A, float), np.asarray(B, float)
    n, m = B.shape
    c = np.atleast_1d(np.asarray(input_bound, float))
    if c.shape != (m,) or not np.all(np.isfinite(c)) or np.any(c <= 0):
        raise ValueError(f"input_bound: need {m} positive finite bounds, got {c}")
    wv = np.atleast_2d(np.asarray(w_vertices, float))
    scale = float(np.max(np.abs(wv)))
    if scale == 0.0:
        raise ValueError("w_vertices: the disturbance set is {0}; no tube feedback is needed")
    wv = wv / scale  # homogeneous: X scales by scale^2, Y too, K not; the input bound by scale
    cs = c / scale
    prob, lam, X, Y = _lmi(A, B, wv, cs)
    best: tuple[float, NDArray[np.float64], NDArray[np.float64], float] | None = None
    for value in LAMBDA_GRID:
        lam.value = float(value)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver="CLARABEL")
        except cp.error.SolverError:
            continue
        if prob.status not in ("optimal", "optimal_inaccurate") or X.value is None:
            continue
        Xv = 0.5 * (X.value + X.value.T)
        if np.min(np.linalg.eigvalsh(Xv)) <= 0:
            continue
        if best is None or prob.value < best[0]:
            best = (float(prob.value), Xv, np.array(Y.value), float(value))
    if best is None:
        raise RuntimeError(
            f"min_tube_gain: the LMI is infeasible for every lambda on the grid (input bound {c}); "
            "raise tube.input_share or shrink W"
        )
    _, Xv, Yv, lam_best = best
    K = Yv @ np.linalg.inv(Xv)
    rho = float(np.max(np.abs(np.linalg.eigvals(A + B @ K))))
    if not rho < 1.0:  # the LMI implies rho <= sqrt(lam) < 1; guard against an inaccurate solve
        raise RuntimeError(f"min_tube_gain: the solved gain is not stabilising (rho = {rho:.6f})")
    P = np.linalg.inv(scale**2 * Xv)
    log.debug("min-tube gain: lambda=%.3f K=%s rho=%.4f", lam_best, K.ravel(), rho)
    return MinTubeGain(K=K, P=0.5 * (P + P.T), lam=lam_best, input_bound=c)


def _lmi(A: NDArray[np.float64], B: NDArray[np.float64], wv: NDArray[np.float64], cs: NDArray[np.float64]):
    """The parametrised problem of the module docstring: (problem, lam parameter, X, Y) for scaled
    vertices ``wv`` and scaled input bounds ``cs``."""
    import cvxpy as cp

    n, m = B.shape
    lam = cp.Parameter(nonneg=True)
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    AXBY = A @ X + B @ Y
    cons = [X >> MIN_EIG * np.eye(n)]
    for w in wv:
        w = w.reshape(n, 1)
        M = cp.bmat(
            [
                [lam * X, np.zeros((n, 1)), AXBY.T],
                [np.zeros((1, n)), cp.reshape(1 - lam, (1, 1), order="C"), w.T],
                [AXBY, w, X],
            ]
        )
        cons.append(0.5 * (M + M.T) >> 0)
    for i in range(m):
        Mi = cp.bmat([[np.array([[cs[i] ** 2]]), Y[i : i + 1, :]], [Y[i : i + 1, :].T, X]])
        cons.append(0.5 * (Mi + Mi.T) >> 0)
    prob = cp.Problem(cp.Minimize(X[0, 0] + TRACE_WEIGHT * cp.trace(X)), cons)
    return prob, lam, X, Y
