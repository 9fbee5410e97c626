"""Origin-centred ellipsoids S(P) = {x : x' P x <= 1}, the invariant tube cross-sections."""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_triangular

__all__ = ["Ellipsoid"]

logger = logging.getLogger(__name__)

SYMMETRY_TOL = 1e-9
"""Largest |P - P'| (relative to max |P|) accepted as symmetric; P is then symmetrised."""

CONTAINS_TOL = 1e-9
"""Default slack on x' P x <= 1 in :meth:`Ellipsoid.contains`."""


class Ellipsoid:
    """Ellipsoid S(P) = {x : x' P x <= 1} with P symmetric positive definite; immutable.

    Parameters
    ----------
    P : (n, n) array_like
        Shape matrix, symmetric (to ``SYMMETRY_TOL``) positive definite, finite.

    Raises
    ------
    ValueError
        If ``P`` is not square, not finite, not symmetric or not positive definite.

    Examples
    --------
    >>> E = Ellipsoid([[4.0, 0.0], [0.0, 1.0]])   # semi-axes 0.5 and 1
    >>> E.support([1.0, 0.0])
    0.5
    """

    __array_ufunc__ = None

    def __init__(self, P: ArrayLike) -> None:
        try:
            P_arr = np.array(P, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"P must be a numeric array: {exc}") from exc
        if P_arr.ndim != 2 or P_arr.shape[0] != P_arr.shape[1] or P_arr.shape[0] < 1:
            raise ValueError(f"P must be a square 2-D array of shape (n, n), got shape {P_arr.shape}")
        if not np.all(np.isfinite(P_arr)):
            raise ValueError("P must be finite, but it has NaN or inf entries")
        asym = float(np.max(np.abs(P_arr - P_arr.T)))
        if asym > SYMMETRY_TOL * max(1.0, float(np.max(np.abs(P_arr)))):
            raise ValueError(f"P must be symmetric, but max |P - P'| = {asym:.3g}")
        P_arr = 0.5 * (P_arr + P_arr.T)
        try:
            L = np.linalg.cholesky(P_arr)
        except np.linalg.LinAlgError:
            lam = float(np.linalg.eigvalsh(P_arr)[0])
            raise ValueError(
                f"P must be positive definite, but its smallest eigenvalue is {lam:.3g}"
            ) from None
        P_arr.setflags(write=False)
        L.setflags(write=False)
        self._P = P_arr
        self._L = L  # P = L L'

    @property
    def P(self) -> NDArray[np.float64]:
        """(n, n) ndarray, read-only: shape matrix."""
        return self._P

    @property
    def dim(self) -> int:
        """Dimension n of the ambient space."""
        return int(self._P.shape[0])

    def _points(self, x: ArrayLike, name: str) -> tuple[NDArray[np.float64], bool]:
        """Validate (n,) -> ((1, n), True) or (k, n) -> ((k, n), False)."""
        X = np.array(x, dtype=float)
        single = X.ndim == 1
        if single:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ValueError(f"{name} must have shape ({self.dim},) or (k, {self.dim}), got {np.shape(x)}")
        if not np.all(np.isfinite(X)):
            raise ValueError(f"{name} must be finite, but it has NaN or inf entries")
        return X, single

    def support(self, d: ArrayLike) -> float | NDArray[np.float64]:
        """Support function h(d) = sqrt(d' P^-1 d).

        Parameters
        ----------
        d : (n,) or (k, n) array_like

        Returns
        -------
        float or (k,) ndarray
        """
        D, single = self._points(d, "d")
        # d' P^-1 d = ||L^-1 d||^2 with P = L L'
        Y = solve_triangular(self._L, D.T, lower=True)
        vals = np.sqrt(np.sum(Y * Y, axis=0))
        return float(vals[0]) if single else vals

    def contains(self, x: ArrayLike, tol: float = CONTAINS_TOL) -> bool | NDArray[np.bool_]:
        """Whether x' P x <= 1 + tol.

        Parameters
        ----------
        x : (n,) or (k, n) array_like
        tol : float

        Returns
        -------
        bool or (k,) ndarray of bool
        """
        X, single = self._points(x, "x")
        q = np.einsum("ki,ij,kj->k", X, self._P, X)
        ok = q <= 1.0 + tol
        return bool(ok[0]) if single else ok

    def bounding_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Smallest axis-aligned box: +-sqrt(diag(P^-1)).

        Returns
        -------
        lo, hi : (n,) ndarray
        """
        hi = np.asarray(self.support(np.eye(self.dim)))
        return -hi, hi

    def boundary(self, n_points: int = 200) -> NDArray[np.float64]:
        """Points on the boundary of a 2-D ellipsoid, for plotting.

        Parameters
        ----------
        n_points : int
            Number of points, >= 3; the curve is closed (the last point equals the first).

        Returns
        -------
        (n_points, 2) ndarray
            Counter-clockwise.
        """
        if self.dim != 2:
            raise ValueError(f"boundary() is for 2-D ellipsoids, this one has dimension {self.dim}")
        if n_points < 3:
            raise ValueError(f"n_points must be >= 3, got {n_points}")
        theta = np.linspace(0.0, 2.0 * np.pi, n_points)
        U = np.vstack([np.cos(theta), np.sin(theta)])
        # x = L^-T u gives x' P x = u' u = 1; L^-T preserves orientation (det > 0)
        return solve_triangular(self._L.T, U, lower=False).T

    def __repr__(self) -> str:
        hi = self.bounding_box()[1]
        fmt = {"float_kind": lambda v: f"{v:.4g}"}
        return f"Ellipsoid(dim={self.dim}, half_widths={np.array2string(hi, separator=', ', formatter=fmt)})"
