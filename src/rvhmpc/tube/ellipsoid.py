"""Invariant ellipsoid of the error dynamics e+ = A_cl e + w, w in W (Sec. IV-B, Kothare et al. 1996).

We look for S(P) = {e : e' P e <= 1} with A_cl S(P) + W subset of S(P). By the S-procedure,
(A_cl e + w)' P (A_cl e + w) <= lam e' P e + (1 - lam) for every vertex w of W, with 0 < lam < 1, is
sufficient (convexity in w covers the hull). With X = P^{-1} and a Schur complement this is the LMI

    [[lam X, 0, X A_cl'], [0, 1 - lam, w'], [A_cl X, w, X]] >= 0     for every vertex w,

linear in X for fixed lam. We minimise trace(X) (a small ellipsoid) and line-search lam on a grid in
(rho(A_cl)^2, 1) (no smaller lam can be feasible: the (1,3) block needs A_cl X A_cl' <= lam X). The LMI
is homogeneous: the ellipsoid for s W is s times the one for W, so the vertices are scaled to unit size
before the solve, keeping the SDP well conditioned for the small per-step disturbances of our models.
The ellipsoid only shapes the facet normals: invariance of the final polytope is certified separately.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["InvariantEllipsoid", "invariant_ellipsoid"]

log = logging.getLogger(__name__)

#: Number of grid points of the S-procedure multiplier lam in (rho(A_cl)^2, 1).
LAMBDA_POINTS = 16
#: Lower bound on the eigenvalues of the scaled X, keeping the problem well posed for degenerate W.
MIN_EIG = 1e-7


@dataclass(frozen=True)
class InvariantEllipsoid:
    """S(P) = {e : e' P e <= 1}.

    Attributes
    ----------
    P : (n, n) ndarray
    lam : float
        The S-procedure multiplier of the best solution.
    """

    P: NDArray[np.float64]
    lam: float

    @property
    def X(self) -> NDArray[np.float64]:
        """P^{-1}, whose square root maps the unit ball onto the ellipsoid."""
        return np.linalg.inv(self.P)

    def support(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """h_S(d) = sqrt(d' P^{-1} d) for rows of d."""
        d = np.atleast_2d(d)
        return np.sqrt(np.einsum("ij,jk,ik->i", d, self.X, d))


def invariant_ellipsoid(A_cl: NDArray[np.float64], w_vertices: NDArray[np.float64]) -> InvariantEllipsoid:
    """Smallest-trace invariant ellipsoid from the LMI above (cvxpy with Clarabel, SCS as fallback).

    Parameters
    ----------
    A_cl : (n, n) ndarray
        Schur-stable closed-loop matrix A + BK.
    w_vertices : (v, n) ndarray
        Vertices of the disturbance set.

    Raises
    ------
    RuntimeError
        When no lam on the grid gives a feasible LMI.
    """
    import cvxpy as cp

    n = A_cl.shape[0]
    w_vertices = np.atleast_2d(np.asarray(w_vertices, float))
    scale = float(np.max(np.abs(w_vertices)))
    if scale == 0.0:
        raise ValueError("w_vertices: the disturbance set is {0}; no ellipsoid is needed")
    w_vertices = w_vertices / scale
    rho2 = float(max(abs(np.linalg.eigvals(A_cl)))) ** 2
    if rho2 >= 1.0:
        raise ValueError(f"A_cl: not Schur stable (spectral radius {np.sqrt(rho2):.6f})")
    grid = rho2 + (1.0 - rho2) * np.linspace(0.02, 0.98, LAMBDA_POINTS)
    lam = cp.Parameter(nonneg=True)
    X = cp.Variable((n, n), symmetric=True)
    cons = [X >> MIN_EIG * np.eye(n)]
    for w in w_vertices:
        w = w.reshape(n, 1)
        M = cp.bmat(
            [
                [lam * X, np.zeros((n, 1)), X @ A_cl.T],
                [np.zeros((1, n)), cp.reshape(1 - lam, (1, 1), order="C"), w.T],
                [A_cl @ X, w, X],
            ]
        )
        cons.append(0.5 * (M + M.T) >> 0)
    prob = cp.Problem(cp.Minimize(cp.trace(X)), cons)
    best: tuple[float, NDArray[np.float64], float] | None = None
    for value in grid:
        lam.value = value
        for solver in ("CLARABEL", "SCS"):
            try:
                with warnings.catch_warnings():
                    # "inaccurate" is acceptable: the ellipsoid only shapes the normals and the
                    # polytope built from them is certified independently.
                    warnings.simplefilter("ignore", UserWarning)
                    prob.solve(solver=solver)
            except cp.error.SolverError:
                continue
            if prob.status in ("optimal", "optimal_inaccurate"):
                break
        if prob.status in ("optimal", "optimal_inaccurate") and X.value is not None:
            Xv = 0.5 * (X.value + X.value.T)
            if np.min(np.linalg.eigvalsh(Xv)) <= 0:
                continue
            tr = float(np.trace(Xv))
            if best is None or tr < best[0]:
                best = (tr, Xv, float(value))
    if best is None:
        raise RuntimeError("invariant_ellipsoid: the LMI is infeasible for every lambda on the grid")
    _, Xv, lam_best = best
    Xv = scale**2 * Xv
    log.debug("invariant ellipsoid: lambda=%.4f trace=%.3e", lam_best, float(np.trace(Xv)))
    P = np.linalg.inv(Xv)
    return InvariantEllipsoid(P=0.5 * (P + P.T), lam=lam_best)
