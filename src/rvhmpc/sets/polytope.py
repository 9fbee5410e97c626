"""H-representation polytopes P = {x : A x <= b} with the set algebra of tube MPC.

The operators read like the paper:

* ``P + Q``  Minkowski sum {p + q : p in P, q in Q}
* ``P + x``  translation by a vector ``x``
* ``P - Q``  Pontryagin difference {x : x + Q subset P} (``Q`` a polytope or an ellipsoid)
* ``M @ P``  linear image {M x : x in P}
* ``P & Q``  intersection
* ``a * P``  scaling {a x : x in P}

Every operator returns a new, immutable :class:`Polytope`. The sets of this project live in one to three
(at most about six) dimensions, so exact vertex-based algorithms (qhull) are used where they are the
simplest exact choice, and linear programs (HiGHS) everywhere else.

Degenerate (lower-dimensional) polytopes such as the vertical disturbance set
W = {0} x {0} x [-0.1, 0.1] are first-class: supports, emptiness, vertices, sums and images are exact for
them too. Boxes (every row of ``A`` has a single non-zero entry) are recognised on construction and use
closed forms.

This module holds the class, its constructors and queries; the algorithms live beside it (see
:mod:`rvhmpc.sets`).
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.sets.algebra import (
    intersection,
    linear_image,
    minkowski_sum,
    pontryagin_difference,
    reflection,
    scaling,
    translation,
)
from rvhmpc.sets.box import box_hrep, box_support, box_vertices, box_volume, detect_box
from rvhmpc.sets.chebyshev import ChebyshevBall, chebyshev_ball
from rvhmpc.sets.checks import as_float_array, check_box_bounds, check_finite, points
from rvhmpc.sets.ellipsoid import Ellipsoid
from rvhmpc.sets.hrep import HRep, has_infeasible_zero_row, irredundant_rows, normalize_rows
from rvhmpc.sets.hull import hull_hrep, hull_volume
from rvhmpc.sets.lp import LPStatus, maximize
from rvhmpc.sets.tolerances import CONTAINS_TOL
from rvhmpc.sets.vertices import order_ccw, polytope_vertices

__all__ = ["CONTAINS_TOL", "ChebyshevBall", "Polytope"]


def _polytope(H: HRep) -> Polytope:
    """A validated :class:`Polytope` from rows computed by the set algebra."""
    return Polytope(H.A, H.b)


class Polytope:
    """Convex polyhedron in H-representation, P = {x : A x <= b}; immutable.

    Parameters
    ----------
    A : (m, n) array_like
        Constraint normals, finite. ``m = 0`` gives the whole space R^n.
    b : (m,) array_like
        Constraint offsets, finite.

    Raises
    ------
    ValueError
        If ``A`` or ``b`` has the wrong shape or a non-finite entry (the message names the field).

    Notes
    -----
    The set may be empty, unbounded or lower-dimensional; methods that need a bounded set (vertices,
    general linear images, projection) say so. A polytope whose rows are all axis-aligned is a box and
    uses closed forms (see :attr:`is_box`).

    Examples
    --------
    >>> X = Polytope.box([-1.0, -2.0], [1.0, 2.0])
    >>> W = Polytope.box([-0.1, -0.1], [0.1, 0.1])
    >>> Z = X - W
    >>> Z.bounding_box()[1]
    array([0.9, 1.9])
    """

    # Make numpy defer ``ndarray @ Polytope`` and ``numpy scalar * Polytope`` to this class.
    __array_ufunc__ = None

    def __init__(self, A: ArrayLike, b: ArrayLike) -> None:
        A_arr = as_float_array(A, "A")
        b_arr = as_float_array(b, "b")
        if A_arr.ndim != 2 or A_arr.shape[1] < 1:
            raise ValueError(f"A must be a 2-D array of shape (m, n) with n >= 1, got shape {A_arr.shape}")
        if b_arr.shape != (A_arr.shape[0],):
            raise ValueError(
                f"b must have shape (m,) = ({A_arr.shape[0]},) to match A of shape {A_arr.shape}, "
                f"got shape {b_arr.shape}"
            )
        check_finite(A_arr, "A")
        check_finite(b_arr, "b")
        A_arr.setflags(write=False)
        b_arr.setflags(write=False)
        self._A = A_arr
        self._b = b_arr
        self._box = detect_box(A_arr, b_arr)
        self._empty: bool | None = None if self._box is None else self._box.empty
        self._bbox: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._vertices: NDArray[np.float64] | None = None

    # ------------------------------------------------------------------ constructors
    @classmethod
    def box(cls, lo: ArrayLike, hi: ArrayLike) -> Polytope:
        """Axis-aligned box {x : lo <= x <= hi}.

        Parameters
        ----------
        lo, hi : (n,) array_like
            Bounds; ``lo`` may hold -inf and ``hi`` +inf (that side is unconstrained, the set is then
            unbounded). ``lo[j] == hi[j]`` gives a degenerate (flat) box.

        Raises
        ------
        ValueError
            On NaN, a shape mismatch, ``lo[j] = +inf``, ``hi[j] = -inf`` or ``lo[j] > hi[j]`` (the
            message names the field and index).
        """
        H = box_hrep(*check_box_bounds(lo, hi))
        return cls(H.A, H.b)

    @classmethod
    def empty(cls, dim: int) -> Polytope:
        """The empty set of R^dim (the single row 0 . x <= -1)."""
        if dim < 1:
            raise ValueError(f"dim must be >= 1, got {dim}")
        H = HRep.empty(dim)
        return cls(H.A, H.b)

    @classmethod
    def from_vertices(cls, V: ArrayLike) -> Polytope:
        """Convex hull of points (qhull; see :func:`rvhmpc.sets.hull.hull_hrep`).

        Parameters
        ----------
        V : (k, n) array_like
            Points (rows), finite, k >= 1. Points need not be extreme and may span a lower-dimensional
            affine subspace (then the result is flat: its affine hull is written as two inequalities
            per missing dimension).

        Returns
        -------
        Polytope
            H-representation of conv(V) in R^n.

        Raises
        ------
        ValueError
            If ``V`` is not a finite 2-D array with at least one row, or qhull fails on it.
        """
        V_arr = as_float_array(V, "V")
        if V_arr.ndim != 2 or V_arr.shape[0] < 1 or V_arr.shape[1] < 1:
            raise ValueError(f"V must be a 2-D array of shape (k, n) with k, n >= 1, got shape {V_arr.shape}")
        check_finite(V_arr, "V")
        H = hull_hrep(V_arr)
        return cls(H.A, H.b)

    # ------------------------------------------------------------------ properties
    @property
    def A(self) -> NDArray[np.float64]:
        """(m, n) ndarray, read-only: constraint normals."""
        return self._A

    @property
    def b(self) -> NDArray[np.float64]:
        """(m,) ndarray, read-only: constraint offsets."""
        return self._b

    @property
    def dim(self) -> int:
        """Dimension n of the ambient space."""
        return int(self._A.shape[1])

    @property
    def n_constraints(self) -> int:
        """Number m of rows of ``A``."""
        return int(self._A.shape[0])

    @property
    def is_box(self) -> bool:
        """True if every row is axis-aligned (closed forms are then used)."""
        return self._box is not None

    # ------------------------------------------------------------------ support and queries
    def support(self, d: ArrayLike) -> float | NDArray[np.float64]:
        """Support function h_P(d) = max_{x in P} d . x (closed form for a box, else one LP per d).

        Parameters
        ----------
        d : (n,) or (k, n) array_like
            Direction(s), finite.

        Returns
        -------
        float or (k,) ndarray
            +inf where P is unbounded in d, -inf for every direction if P is empty.
        """
        D, single = points(d, self.dim, "d")
        if self._box is not None:
            vals = box_support(self._box, D)
        elif self._empty:
            vals = np.full(D.shape[0], -np.inf)
        else:
            vals = np.empty(D.shape[0])
            for k, dk in enumerate(D):
                sol = maximize(dk, self._A, self._b)
                vals[k] = sol.value
                if sol.status is LPStatus.INFEASIBLE:
                    self._empty = True
                    vals[:] = -np.inf
                    break
                self._empty = False
        return float(vals[0]) if single else vals

    def contains(
        self, other: ArrayLike | Polytope | Ellipsoid, tol: float = CONTAINS_TOL
    ) -> bool | NDArray[np.bool_]:
        """Whether a point (or each of several points) or a set lies in P.

        Parameters
        ----------
        other : (n,) or (k, n) array_like, Polytope or Ellipsoid
            A set ``S`` is contained if h_S(A_i) <= b_i + tol ||A_i|| for every row (one LP per row for a
            polytope); the empty set is contained in everything.
        tol : float
            Allowed violation, as a distance along each unit-normalised row.

        Returns
        -------
        bool or (k,) ndarray of bool
        """
        norms = np.linalg.norm(self._A, axis=1)
        if isinstance(other, (Polytope, Ellipsoid)):
            if other.dim != self.dim:
                raise ValueError(f"other has dimension {other.dim}, expected {self.dim}")
            if self.n_constraints == 0:
                return True
            h = np.asarray(other.support(self._A), dtype=float)
            return bool(np.all(h <= self._b + tol * norms))
        X, single = points(other, self.dim, "x")
        ok = np.all(X @ self._A.T <= self._b + tol * norms, axis=1)
        return bool(ok[0]) if single else ok

    def __contains__(self, point: ArrayLike) -> bool:
        """``x in P`` for a single point (n,) with the default tolerance."""
        X, single = points(point, self.dim, "x")
        if not single:
            raise ValueError("`in` takes a single point of shape (n,); use contains() for several")
        return bool(self.contains(X[0]))

    def equals(self, other: Polytope, tol: float = CONTAINS_TOL) -> bool:
        """Set equality up to ``tol``, by mutual containment."""
        return bool(self.contains(other, tol) and other.contains(self, tol))

    def is_empty(self) -> bool:
        """True if no x satisfies A x <= b (decided within HiGHS's feasibility tolerance)."""
        if self._empty is None:
            if has_infeasible_zero_row(self._A, self._b):
                self._empty = True
            else:
                sol = maximize(np.zeros(self.dim), self._A, self._b)
                self._empty = sol.status is LPStatus.INFEASIBLE
        return self._empty

    def bounding_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Smallest axis-aligned box containing P.

        Returns
        -------
        lo, hi : (n,) ndarray, read-only
            -inf / +inf where P is unbounded; ``lo = +inf, hi = -inf`` for an empty P.
        """
        if self._bbox is None:
            if self._box is not None:
                if self._box.empty:
                    lo, hi = np.full(self.dim, np.inf), np.full(self.dim, -np.inf)
                else:
                    lo, hi = self._box.lo.copy(), self._box.hi.copy()
            else:
                eye = np.eye(self.dim)
                h = np.asarray(self.support(np.vstack([eye, -eye])))
                hi, lo = h[: self.dim], -h[self.dim :]
            lo.setflags(write=False)
            hi.setflags(write=False)
            self._bbox = (lo, hi)
        return self._bbox

    def is_bounded(self) -> bool:
        """True if P is bounded (the empty set is bounded)."""
        if self.is_empty():
            return True
        lo, hi = self.bounding_box()
        return bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))

    def _scale(self) -> float:
        """Size of a bounded, non-empty P, for relative tolerances."""
        lo, hi = self.bounding_box()
        return max(1.0, float(np.max(np.abs(lo))), float(np.max(np.abs(hi))))

    def chebyshev_ball(self) -> ChebyshevBall:
        """Largest Euclidean ball {c + r u : ||u|| <= 1} inside P (an LP, :mod:`rvhmpc.sets.chebyshev`).

        Returns
        -------
        ChebyshevBall
            ``radius`` is 0 for a degenerate (lower-dimensional) polytope.

        Raises
        ------
        ValueError
            If P is empty, or contains balls of every radius (e.g. a half-space).
        """
        if self.is_empty():
            raise ValueError("the polytope is empty and has no Chebyshev center")
        return chebyshev_ball(normalize_rows(self._A, self._b))

    def chebyshev_center(self) -> NDArray[np.float64]:
        """(n,) ndarray: center of the largest inscribed ball (see :meth:`chebyshev_ball`)."""
        return self.chebyshev_ball().center

    def vertices(self) -> NDArray[np.float64]:
        """Vertices of a bounded P (algorithms in :mod:`rvhmpc.sets.vertices`).

        Full-dimensional sets use qhull's half-space intersection from the Chebyshev center;
        degenerate ones enumerate the basic feasible solutions (exact, cost ~ C(m, n)).
        Meant for n = 1..3.

        Returns
        -------
        (v, n) ndarray, read-only
            In 2-D ordered counter-clockwise (ready for plotting); (0, n) if P is empty.

        Raises
        ------
        ValueError
            If P is unbounded.
        """
        if self._vertices is None:
            self._vertices = self._compute_vertices()
            self._vertices.setflags(write=False)
        return self._vertices

    def _compute_vertices(self) -> NDArray[np.float64]:
        """(v, n) vertices of P, uncached: closed form for a box, else :func:`polytope_vertices`."""
        n = self.dim
        if self.is_empty():
            return np.zeros((0, n))
        if not self.is_bounded():
            raise ValueError("vertices() needs a bounded polytope; this one is unbounded")
        if self._box is not None:
            V = box_vertices(self._box)
        else:
            V = polytope_vertices(normalize_rows(self._A, self._b), self.chebyshev_ball(), self._scale())
        return order_ccw(V) if n == 2 else V

    def volume(self) -> float:
        """Lebesgue measure: 0 if empty or degenerate, +inf if unbounded."""
        if self._box is not None:
            return box_volume(self._box)
        if self.is_empty():
            return 0.0
        if not self.is_bounded():
            return float("inf")
        return hull_volume(self.vertices())

    # ------------------------------------------------------------------ reductions
    def minimal(self) -> Polytope:
        """The same set without redundant rows (one LP per row); rows keep their original scaling.

        See :func:`rvhmpc.sets.hrep.irredundant_rows`. An empty polytope becomes :meth:`empty`.
        """
        n = self.dim
        if self._box is not None:
            if self._box.empty:
                return Polytope.empty(n)
            return _polytope(box_hrep(self._box.lo, self._box.hi))
        if self.is_empty():
            return Polytope.empty(n)
        norms = np.linalg.norm(self._A, axis=1)
        nonzero = np.flatnonzero(norms > 0)
        An = self._A[nonzero] / norms[nonzero, None]
        bn = self._b[nonzero] / norms[nonzero]
        rows = nonzero[irredundant_rows(An, bn)]
        return Polytope(self._A[rows], self._b[rows])

    def project(self, dims: Sequence[int]) -> Polytope:
        """Projection {x[dims] : x in P} onto some coordinates (e.g. a 3-D tube onto 2-D for plotting).

        Parameters
        ----------
        dims : sequence of int
            Distinct coordinate indices, in the order of the result's axes.

        Raises
        ------
        ValueError
            On bad indices, or if P is unbounded and not a box.
        """
        idx = [int(k) for k in dims]
        if not idx or len(set(idx)) != len(idx) or any(k < 0 or k >= self.dim for k in idx):
            raise ValueError(f"dims must be distinct indices in [0, {self.dim}), got {list(dims)}")
        if self._box is not None:
            if self._box.empty:
                return Polytope.empty(len(idx))
            return _polytope(box_hrep(self._box.lo[idx], self._box.hi[idx]))
        if self.is_empty():
            return Polytope.empty(len(idx))
        if not self.is_bounded():
            raise ValueError("project() needs a bounded polytope (or a box); this one is unbounded")
        return _polytope(hull_hrep(self.vertices()[:, idx]))

    # ------------------------------------------------------------------ set algebra (rvhmpc.sets.algebra)
    def __add__(self, other: Any) -> Polytope:
        """``P + Q`` Minkowski sum, ``P + x`` translation by a vector (n,)."""
        if isinstance(other, Polytope):
            return _polytope(minkowski_sum(self, other))
        if isinstance(other, Ellipsoid):
            return NotImplemented
        return _polytope(translation(self, other))

    def __radd__(self, other: Any) -> Polytope:
        """``x + P`` translation by a vector (n,)."""
        if isinstance(other, (Polytope, Ellipsoid)):
            return NotImplemented
        return _polytope(translation(self, other))

    def __sub__(self, other: Any) -> Polytope:
        """``P - Q`` Pontryagin difference (Q a Polytope or Ellipsoid), ``P - x`` translation by -x."""
        if isinstance(other, (Polytope, Ellipsoid)):
            return _polytope(pontryagin_difference(self, other))
        return _polytope(translation(self, -as_float_array(other, "x")))

    def __rsub__(self, other: Any) -> Polytope:
        """``x - P`` = {x - p : p in P} for a vector x (n,)."""
        if isinstance(other, (Polytope, Ellipsoid)):
            return NotImplemented
        return _polytope(translation(-self, other))

    def __neg__(self) -> Polytope:
        """``-P`` = {-x : x in P}."""
        return _polytope(reflection(self))

    def __and__(self, other: Any) -> Polytope:
        """``P & Q`` intersection."""
        if not isinstance(other, Polytope):
            return NotImplemented
        return _polytope(intersection(self, other))

    def __mul__(self, alpha: Any) -> Polytope:
        """``P * alpha`` = {alpha x : x in P} for a real scalar alpha."""
        if isinstance(alpha, (bool, np.bool_)) or not isinstance(alpha, Real):
            return NotImplemented
        return _polytope(scaling(self, float(alpha)))

    def __rmul__(self, alpha: Any) -> Polytope:
        """``alpha * P`` = {alpha x : x in P}."""
        return self.__mul__(alpha)

    def __rmatmul__(self, M: Any) -> Polytope:
        """``M @ P`` = {M x : x in P} for M of shape (p, n) (see :func:`rvhmpc.sets.algebra.linear_image`).

        Exact in every case: an invertible square M maps the rows (A M^-1 y <= b); p = 1 gives the
        interval [-h_P(-M), h_P(M)] (also for unbounded P); otherwise the hull of the mapped vertices
        (P bounded).
        """
        if isinstance(M, (Polytope, Ellipsoid)):
            return NotImplemented
        return _polytope(linear_image(M, self))

    def __repr__(self) -> str:
        if self._box is not None and not self._box.empty:
            fmt = {"float_kind": lambda v: f"{v:.4g}"}
            lo = np.array2string(self._box.lo + 0.0, separator=", ", formatter=fmt)  # + 0.0 drops "-0"
            hi = np.array2string(self._box.hi + 0.0, separator=", ", formatter=fmt)
            return f"Polytope.box(lo={lo}, hi={hi})"
        state = ", empty" if self._empty else ""
        return f"Polytope(dim={self.dim}, n_constraints={self.n_constraints}{state})"
