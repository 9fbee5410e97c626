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
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from enum import Enum
from itertools import combinations, product
from numbers import Real
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from rvhmpc.sets.ellipsoid import Ellipsoid

__all__ = ["ChebyshevBall", "Polytope"]

logger = logging.getLogger(__name__)

CONTAINS_TOL = 1e-7
"""Default containment tolerance, a distance along each unit-normalised row of ``A``."""

EMPTY_BOX_TOL = 1e-9
"""A box with lo_j > hi_j by at most this (relative) amount is a degenerate point, not empty."""

REDUNDANCY_TOL = 1e-9
"""A row is redundant when the others keep ``A_i x`` within this (relative) amount of ``b_i``."""

FULL_DIM_TOL = 1e-8
"""Chebyshev radius (relative to the set's scale) above which a polytope is full-dimensional."""

VERTEX_MERGE_TOL = 1e-8
"""Points closer than this (relative to the set's scale) are one vertex."""

VERTEX_FEAS_TOL = 1e-9
"""Feasibility tolerance (relative) of candidate vertices in the enumeration fallback."""

BASIS_DET_TOL = 1e-10
"""Smallest |det| of n unit-normalised rows treated as a vertex-defining basis."""

AFFINE_RANK_TOL = 1e-10
"""Singular values of centred vertices below this (relative) value span no dimension."""

SNAP_TOL = 1e-12
"""Entries of a unit-normalised row below this magnitude are rounded to zero (keeps boxes boxes)."""

FACET_MERGE_TOL = 1e-9
"""Unit-normalised rows closer than this (normal and offset, relative) are one half-space."""

INVERTIBLE_COND = 1e10
"""A square map with a condition number below this is inverted exactly in ``M @ P``."""

MAX_VERTEX_BASES = 200_000
"""Largest number of row subsets the vertex-enumeration fallback tries before reducing rows first."""


class _LPStatus(Enum):
    """Outcome of a linear program."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"


@dataclass(frozen=True)
class ChebyshevBall:
    """Largest Euclidean ball inside a polytope.

    Attributes
    ----------
    center : (n,) ndarray
    radius : float
        Zero for a degenerate (lower-dimensional) polytope.
    """

    center: NDArray[np.float64]
    radius: float


@dataclass(frozen=True)
class _Box:
    """Closed-form data of a polytope whose rows are all axis-aligned."""

    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    empty: bool


def _maximize(
    c: NDArray[np.float64], A: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[_LPStatus, float, NDArray[np.float64] | None]:
    """Solve max c.x s.t. A x <= b, x free, with HiGHS.

    Returns
    -------
    status : _LPStatus
    value : float
        Optimal value, +inf if unbounded, -inf if infeasible.
    x : (n,) ndarray or None
        A maximiser when ``status`` is OPTIMAL.
    """
    n = c.shape[0]
    if A.shape[0] == 0:
        if not np.any(c):
            return _LPStatus.OPTIMAL, 0.0, np.zeros(n)
        return _LPStatus.UNBOUNDED, np.inf, None
    res = linprog(-c, A_ub=A, b_ub=b, bounds=(None, None), method="highs")
    if res.status == 0:
        return _LPStatus.OPTIMAL, float(-res.fun), np.asarray(res.x, dtype=float)
    if res.status == 2:
        return _LPStatus.INFEASIBLE, -np.inf, None
    if res.status == 3:
        return _LPStatus.UNBOUNDED, np.inf, None
    if res.status == 4 and "unbounded" in str(res.message).lower():
        # HiGHS could not tell "unbounded" from "infeasible": decide feasibility separately.
        feas = linprog(np.zeros(n), A_ub=A, b_ub=b, bounds=(None, None), method="highs")
        if feas.status == 2:
            return _LPStatus.INFEASIBLE, -np.inf, None
        if feas.status == 0:
            return _LPStatus.UNBOUNDED, np.inf, None
    raise RuntimeError(f"HiGHS failed on a support LP: {res.message}")


def _as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Copy ``value`` into a float array, or raise a ValueError naming ``name``."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from exc


def _check_finite(arr: NDArray[np.float64], name: str) -> None:
    """Raise a ValueError naming ``name`` and the first bad entry if ``arr`` is not finite."""
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        kind = "NaN" if np.isnan(arr[idx]) else "inf"
        where = idx[0] if len(idx) == 1 else idx
        raise ValueError(f"{name} must be finite, but {name}[{where}] is {kind}")


def _directions(d: ArrayLike, n: int) -> tuple[NDArray[np.float64], bool]:
    """Validate directions: (n,) -> ((1, n), True), (k, n) -> ((k, n), False)."""
    D = _as_float_array(d, "d")
    single = D.ndim == 1
    if single:
        D = D[None, :]
    if D.ndim != 2 or D.shape[1] != n:
        raise ValueError(f"d must have shape ({n},) or (k, {n}), got {np.shape(d)}")
    _check_finite(D, "d")
    return D, single


def _box_support(box: _Box, D: NDArray[np.float64]) -> NDArray[np.float64]:
    """Closed-form support of a box in the directions D (k, n) -> (k,)."""
    if box.empty:
        return np.full(D.shape[0], -np.inf)
    with np.errstate(invalid="ignore"):
        terms = np.where(D > 0, D * box.hi, np.where(D < 0, D * box.lo, 0.0))
    return terms.sum(axis=1)


def _detect_box(A: NDArray[np.float64], b: NDArray[np.float64]) -> _Box | None:
    """Return box data if every row of A has at most one non-zero entry, else None."""
    nnz = np.count_nonzero(A, axis=1)
    if np.any(nnz > 1):
        return None
    n = A.shape[1]
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    empty = bool(np.any(b[nnz == 0] < 0.0))
    for i in np.flatnonzero(nnz == 1):
        j = int(np.flatnonzero(A[i])[0])
        bound = b[i] / A[i, j]
        if A[i, j] > 0:
            hi[j] = min(hi[j], bound)
        else:
            lo[j] = max(lo[j], bound)
    crossed = lo > hi
    if np.any(crossed):
        gap = lo[crossed] - hi[crossed]
        scale = np.maximum(1.0, np.maximum(np.abs(lo[crossed]), np.abs(hi[crossed])))
        if np.any(gap > EMPTY_BOX_TOL * scale):
            empty = True
        else:  # rounding made a degenerate interval cross; treat it as the midpoint
            mid = 0.5 * (lo[crossed] + hi[crossed])
            lo[crossed] = mid
            hi[crossed] = mid
    lo.setflags(write=False)
    hi.setflags(write=False)
    return _Box(lo=lo, hi=hi, empty=empty)


def _normalize_rows(
    A: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    """Scale rows to unit norm and drop zero rows.

    Returns
    -------
    An : (m', n) ndarray
    bn : (m',) ndarray
    infeasible_zero_row : bool
        True if a dropped zero row reads 0 <= b_i with b_i < 0 (the set is empty).
    """
    norms = np.linalg.norm(A, axis=1)
    zero = norms == 0.0
    infeasible = bool(np.any(b[zero] < 0.0))
    keep = ~zero
    return A[keep] / norms[keep, None], b[keep] / norms[keep], infeasible


def _snap_rows(
    A: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit-normalise rows, round tiny entries to zero and renormalise."""
    An, bn, _ = _normalize_rows(A, b)
    An = np.where(np.abs(An) < SNAP_TOL, 0.0, An)
    norms = np.linalg.norm(An, axis=1)
    return An / norms[:, None], bn / norms


def _merge_rows(
    An: NDArray[np.float64], bn: NDArray[np.float64], keep: str
) -> NDArray[np.intp]:
    """Indices of representatives of (near-)parallel unit rows; ``keep`` is "min" or "max" offset."""
    chosen: list[int] = []
    for i in range(An.shape[0]):
        for pos, j in enumerate(chosen):
            if np.max(np.abs(An[i] - An[j])) <= FACET_MERGE_TOL:
                better = bn[i] < bn[j] if keep == "min" else bn[i] > bn[j]
                if better:
                    chosen[pos] = i
                break
        else:
            chosen.append(i)
    return np.array(chosen, dtype=np.intp)


def _unique_points(V: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
    """Greedily merge points closer than ``tol`` (max-norm)."""
    kept: list[NDArray[np.float64]] = []
    for v in V:
        if not any(np.max(np.abs(v - w)) <= tol for w in kept):
            kept.append(v)
    return np.array(kept, dtype=float).reshape(-1, V.shape[1])


def _order_ccw(V: NDArray[np.float64]) -> NDArray[np.float64]:
    """Order 2-D points counter-clockwise around their centroid."""
    if V.shape[0] < 3:
        return V
    c = V.mean(axis=0)
    angles = np.arctan2(V[:, 1] - c[1], V[:, 0] - c[0])
    return V[np.argsort(angles, kind="stable")]


def _enumerate_vertices(
    An: NDArray[np.float64], bn: NDArray[np.float64], scale: float
) -> NDArray[np.float64]:
    """All basic feasible solutions of {x : An x <= bn}: the vertices of a bounded polytope.

    Exact for degenerate (lower-dimensional) polytopes, where qhull's half-space intersection
    cannot be used. Cost grows like C(m, n).
    """
    m, n = An.shape
    bases = np.array(list(combinations(range(m), n)), dtype=np.intp).reshape(-1, n)
    A_sub = An[bases]
    b_sub = bn[bases]
    regular = np.abs(np.linalg.det(A_sub)) > BASIS_DET_TOL
    if not np.any(regular):
        return np.zeros((0, n))
    X = np.linalg.solve(A_sub[regular], b_sub[regular][..., None])[..., 0]
    feasible = np.all(X @ An.T <= bn + VERTEX_FEAS_TOL * scale, axis=1)
    return _unique_points(X[feasible], VERTEX_MERGE_TOL * scale)


def _affine_rank(V: NDArray[np.float64]) -> int:
    """Dimension of the affine hull of the rows of V."""
    if V.shape[0] <= 1:
        return 0
    s = np.linalg.svd(V - V.mean(axis=0), compute_uv=False)
    scale = max(1.0, float(np.max(np.abs(V))))
    return int(np.sum(s > AFFINE_RANK_TOL * scale))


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
        A_arr = _as_float_array(A, "A")
        b_arr = _as_float_array(b, "b")
        if A_arr.ndim != 2 or A_arr.shape[1] < 1:
            raise ValueError(f"A must be a 2-D array of shape (m, n) with n >= 1, got shape {A_arr.shape}")
        if b_arr.shape != (A_arr.shape[0],):
            raise ValueError(
                f"b must have shape (m,) = ({A_arr.shape[0]},) to match A of shape {A_arr.shape}, "
                f"got shape {b_arr.shape}"
            )
        _check_finite(A_arr, "A")
        _check_finite(b_arr, "b")
        A_arr.setflags(write=False)
        b_arr.setflags(write=False)
        self._A = A_arr
        self._b = b_arr
        self._box = _detect_box(A_arr, b_arr)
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
        lo_arr = _as_float_array(lo, "lo")
        hi_arr = _as_float_array(hi, "hi")
        if lo_arr.ndim != 1 or lo_arr.shape[0] < 1:
            raise ValueError(f"lo must have shape (n,) with n >= 1, got shape {lo_arr.shape}")
        if hi_arr.shape != lo_arr.shape:
            raise ValueError(f"hi must have the shape of lo {lo_arr.shape}, got shape {hi_arr.shape}")
        for name, arr in (("lo", lo_arr), ("hi", hi_arr)):
            if np.any(np.isnan(arr)):
                j = int(np.flatnonzero(np.isnan(arr))[0])
                raise ValueError(f"{name} must not be NaN, but {name}[{j}] is")
        if np.any(lo_arr == np.inf):
            j = int(np.flatnonzero(lo_arr == np.inf)[0])
            raise ValueError(f"lo[{j}] is +inf; a lower bound must be < +inf")
        if np.any(hi_arr == -np.inf):
            j = int(np.flatnonzero(hi_arr == -np.inf)[0])
            raise ValueError(f"hi[{j}] is -inf; an upper bound must be > -inf")
        if np.any(lo_arr > hi_arr):
            j = int(np.flatnonzero(lo_arr > hi_arr)[0])
            raise ValueError(f"lo[{j}] = {lo_arr[j]} > hi[{j}] = {hi_arr[j]}; a box needs lo <= hi")
        n = lo_arr.shape[0]
        eye = np.eye(n)
        up = np.isfinite(hi_arr)
        down = np.isfinite(lo_arr)
        A = np.vstack([eye[up], -eye[down]])
        b = np.concatenate([hi_arr[up], -lo_arr[down]])
        return cls(A, b)

    @classmethod
    def empty(cls, dim: int) -> Polytope:
        """The empty set of R^dim (the single row 0 . x <= -1)."""
        if dim < 1:
            raise ValueError(f"dim must be >= 1, got {dim}")
        return cls(np.zeros((1, dim)), np.array([-1.0]))

    @classmethod
    def from_vertices(cls, V: ArrayLike) -> Polytope:
        """Convex hull of points.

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
        V_arr = _as_float_array(V, "V")
        if V_arr.ndim != 2 or V_arr.shape[0] < 1 or V_arr.shape[1] < 1:
            raise ValueError(f"V must be a 2-D array of shape (k, n) with k, n >= 1, got shape {V_arr.shape}")
        _check_finite(V_arr, "V")
        n = V_arr.shape[1]
        if n == 1:
            return cls.box(V_arr.min(axis=0), V_arr.max(axis=0))
        rank = _affine_rank(V_arr)
        if rank == 0:
            c = V_arr.mean(axis=0)
            return cls.box(c, c)
        if rank == n:
            A_h, b_h = cls._hull_halfspaces(V_arr)
        else:
            c = V_arr.mean(axis=0)
            _, _, Vt = np.linalg.svd(V_arr - c)
            basis = Vt[:rank].T  # (n, r): directions the points span
            normal = Vt[rank:].T  # (n, n - r): directions they do not
            Y = (V_arr - c) @ basis
            if rank == 1:
                A_y = np.array([[1.0], [-1.0]])
                b_y = np.array([Y.max(), -Y.min()])
            else:
                A_y, b_y = cls._hull_halfspaces(Y)
            A_in = A_y @ basis.T
            b_in = b_y + A_in @ c
            A_eq = normal.T
            b_eq = A_eq @ c
            A_h = np.vstack([A_in, A_eq, -A_eq])
            b_h = np.concatenate([b_in, b_eq, -b_eq])
        An, bn = _snap_rows(A_h, b_h)
        keep = _merge_rows(An, bn, keep="max")
        return cls(An[keep], bn[keep])

    @staticmethod
    def _hull_halfspaces(V: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Facet half-spaces (A, b) of the full-dimensional hull of V (may repeat coplanar facets)."""
        try:
            hull = ConvexHull(V)
        except QhullError as exc:
            raise ValueError(f"V: qhull could not build the hull of {V.shape[0]} points: {exc}") from exc
        return hull.equations[:, :-1], -hull.equations[:, -1]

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
        """Support function h_P(d) = max_{x in P} d . x.

        Parameters
        ----------
        d : (n,) or (k, n) array_like
            Direction(s), finite.

        Returns
        -------
        float or (k,) ndarray
            +inf where P is unbounded in d, -inf for every direction if P is empty.
        """
        D, single = _directions(d, self.dim)
        if self._box is not None:
            vals = _box_support(self._box, D)
        elif self._empty:
            vals = np.full(D.shape[0], -np.inf)
        else:
            vals = np.empty(D.shape[0])
            for k, dk in enumerate(D):
                status, vals[k], _ = _maximize(dk, self._A, self._b)
                if status is _LPStatus.INFEASIBLE:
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
        X, single = _directions(other, self.dim)
        ok = np.all(X @ self._A.T <= self._b + tol * norms, axis=1)
        return bool(ok[0]) if single else ok

    def __contains__(self, point: ArrayLike) -> bool:
        """``x in P`` for a single point (n,) with the default tolerance."""
        X, single = _directions(point, self.dim)
        if not single:
            raise ValueError("`in` takes a single point of shape (n,); use contains() for several")
        return bool(self.contains(X[0]))

    def equals(self, other: Polytope, tol: float = CONTAINS_TOL) -> bool:
        """Set equality up to ``tol``, by mutual containment."""
        return bool(self.contains(other, tol) and other.contains(self, tol))

    def is_empty(self) -> bool:
        """True if no x satisfies A x <= b (decided within HiGHS's feasibility tolerance)."""
        if self._empty is None:
            _, _, infeasible = _normalize_rows(self._A, self._b)
            if infeasible:
                self._empty = True
            else:
                status, _, _ = _maximize(np.zeros(self.dim), self._A, self._b)
                self._empty = status is _LPStatus.INFEASIBLE
        return self._empty

    def bounding_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Smallest axis-aligned box containing P.

        Returns
        -------
        lo, hi : (n,) ndarray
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
        """Largest Euclidean ball {c + r u : ||u|| <= 1} inside P (an LP).

        Returns
        -------
        ChebyshevBall
            ``radius`` is 0 for a degenerate (lower-dimensional) polytope.

        Raises
        ------
        ValueError
            If P is empty, or contains balls of every radius (e.g. a half-space).
        """
        n = self.dim
        An, bn, infeasible = _normalize_rows(self._A, self._b)
        if infeasible or self.is_empty():
            raise ValueError("the polytope is empty and has no Chebyshev center")
        if An.shape[0] == 0:
            raise ValueError("the polytope is the whole space; its Chebyshev radius is unbounded")
        c = np.zeros(n + 1)
        c[-1] = 1.0
        A_lp = np.vstack([np.hstack([An, np.ones((An.shape[0], 1))]), -c[None, :]])  # last row: -r <= 0
        b_lp = np.concatenate([bn, [0.0]])
        status, radius, x = _maximize(c, A_lp, b_lp)
        if status is _LPStatus.UNBOUNDED:
            raise ValueError("the polytope contains balls of every radius; its Chebyshev center is undefined")
        if status is _LPStatus.INFEASIBLE or x is None:
            raise ValueError("the polytope is empty and has no Chebyshev center")
        center = x[:n].copy()
        center.setflags(write=False)
        return ChebyshevBall(center=center, radius=max(0.0, radius))

    def chebyshev_center(self) -> NDArray[np.float64]:
        """(n,) ndarray: center of the largest inscribed ball (see :meth:`chebyshev_ball`)."""
        return self.chebyshev_ball().center

    def vertices(self) -> NDArray[np.float64]:
        """Vertices of a bounded P.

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
        n = self.dim
        if self.is_empty():
            return np.zeros((0, n))
        if not self.is_bounded():
            raise ValueError("vertices() needs a bounded polytope; this one is unbounded")
        if self._box is not None:
            axes = [np.unique([lo, hi]) for lo, hi in zip(self._box.lo, self._box.hi)]
            V = np.array(list(product(*axes)), dtype=float).reshape(-1, n)
            return _order_ccw(V) if n == 2 else V
        scale = self._scale()
        An, bn, _ = _normalize_rows(self._A, self._b)
        V: NDArray[np.float64] | None = None
        ball = self.chebyshev_ball()
        if ball.radius > FULL_DIM_TOL * scale:
            V = self._halfspace_vertices(An, bn, ball.center, scale)
        if V is None:
            if math.comb(len(An), n) > MAX_VERTEX_BASES:
                reduced = self.minimal()
                An, bn, _ = _normalize_rows(reduced.A, reduced.b)
            V = _enumerate_vertices(An, bn, scale)
        return _order_ccw(V) if n == 2 else V

    @staticmethod
    def _halfspace_vertices(
        An: NDArray[np.float64], bn: NDArray[np.float64], interior: NDArray[np.float64], scale: float
    ) -> NDArray[np.float64] | None:
        """Vertices by qhull half-space intersection; None if qhull fails or the result is not exact."""
        n = An.shape[1]
        try:
            hs = HalfspaceIntersection(np.hstack([An, -bn[:, None]]), np.asarray(interior, dtype=float))
            V = _unique_points(hs.intersections, VERTEX_MERGE_TOL * scale)
            V = V[ConvexHull(V).vertices]
        except (QhullError, ValueError) as exc:
            logger.debug("half-space intersection failed (%s); enumerating vertices instead", exc)
            return None
        if V.shape[0] < n + 1 or np.any(V @ An.T > bn + VERTEX_FEAS_TOL * scale * 1e2):
            logger.debug("half-space intersection gave an inexact vertex set; enumerating instead")
            return None
        return V

    def volume(self) -> float:
        """Lebesgue measure: 0 if empty or degenerate, +inf if unbounded."""
        if self._box is not None:
            if self._box.empty:
                return 0.0
            return float(np.prod(self._box.hi - self._box.lo))
        if self.is_empty():
            return 0.0
        if not self.is_bounded():
            return float("inf")
        V = self.vertices()
        if _affine_rank(V) < self.dim:
            return 0.0
        return float(ConvexHull(V).volume)

    # ------------------------------------------------------------------ reductions
    def minimal(self) -> Polytope:
        """The same set without redundant rows (one LP per row); rows keep their original scaling.

        A row i is redundant if max A_i x over the other kept rows stays within ``REDUNDANCY_TOL`` of
        b_i. An empty polytope becomes :meth:`empty`.
        """
        n = self.dim
        if self._box is not None:
            if self._box.empty:
                return Polytope.empty(n)
            return Polytope.box(self._box.lo, self._box.hi)
        if self.is_empty():
            return Polytope.empty(n)
        norms = np.linalg.norm(self._A, axis=1)
        nonzero = np.flatnonzero(norms > 0)
        An = self._A[nonzero] / norms[nonzero, None]
        bn = self._b[nonzero] / norms[nonzero]
        cand = _merge_rows(An, bn, keep="min")
        keep = list(cand)
        for i in cand:
            others = [j for j in keep if j != i]
            A_lp = np.vstack([An[others], An[i][None, :]])
            b_lp = np.concatenate([bn[others], [bn[i] + 1.0]])
            status, val, _ = _maximize(An[i], A_lp, b_lp)
            if status is _LPStatus.OPTIMAL and val <= bn[i] + REDUNDANCY_TOL * (1.0 + abs(bn[i])):
                keep.remove(i)
        rows = nonzero[np.array(keep, dtype=np.intp)]
        logger.debug("minimal(): kept %d of %d rows", rows.size, self.n_constraints)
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
            return Polytope.box(self._box.lo[idx], self._box.hi[idx])
        if self.is_empty():
            return Polytope.empty(len(idx))
        if not self.is_bounded():
            raise ValueError("project() needs a bounded polytope (or a box); this one is unbounded")
        return Polytope.from_vertices(self.vertices()[:, idx])

    # ------------------------------------------------------------------ set algebra
    def _check_same_dim(self, other: Polytope | Ellipsoid, op: str) -> None:
        if other.dim != self.dim:
            raise ValueError(f"{op}: dimensions differ ({self.dim} and {other.dim})")

    def _translate(self, x: ArrayLike) -> Polytope:
        t = _as_float_array(x, "x")
        if t.shape != (self.dim,):
            raise ValueError(f"x must have shape ({self.dim},) to translate the polytope, got {t.shape}")
        _check_finite(t, "x")
        return Polytope(self._A, self._b + self._A @ t)

    def _minkowski_sum(self, other: Polytope) -> Polytope:
        self._check_same_dim(other, "Minkowski sum")
        n = self.dim
        if self.is_empty() or other.is_empty():
            return Polytope.empty(n)
        if self._box is not None and other._box is not None:
            return Polytope.box(self._box.lo + other._box.lo, self._box.hi + other._box.hi)
        if n <= 2:
            # In 1-D and 2-D every facet normal of P + Q is a facet normal of P or of Q, and any
            # H-representation lists all facet normals, so the union of the rows is exact.
            An_p, _, _ = _normalize_rows(self._A, self._b)
            An_q, _, _ = _normalize_rows(other._A, other._b)
            D = np.vstack([An_p, An_q])
            D = D[_merge_rows(D, np.zeros(D.shape[0]), keep="min")]
            h = np.asarray(self.support(D)) + np.asarray(other.support(D))
            finite = np.isfinite(h)
            return Polytope(D[finite], h[finite])
        if self.is_bounded() and other.is_bounded():
            Vp, Vq = self.vertices(), other.vertices()
            sums = (Vp[:, None, :] + Vq[None, :, :]).reshape(-1, n)
            return Polytope.from_vertices(sums)
        raise NotImplementedError(
            "Minkowski sum in dimension >= 3 needs both operands bounded, or both boxes"
        )

    def _pontryagin_difference(self, other: Polytope | Ellipsoid) -> Polytope:
        """{x : x + Q subset P} = {x : A_i x <= b_i - h_Q(A_i)} (exact)."""
        self._check_same_dim(other, "Pontryagin difference")
        if self.n_constraints == 0:
            return Polytope(self._A, self._b)
        h = np.asarray(other.support(self._A), dtype=float)
        if np.any(h == np.inf):
            return Polytope.empty(self.dim)
        b_new = self._b - h
        keep = np.isfinite(b_new)  # Q empty gives +inf rows: P - {} is the whole space
        return Polytope(self._A[keep], b_new[keep])

    def __add__(self, other: Any) -> Polytope:
        """``P + Q`` Minkowski sum, ``P + x`` translation by a vector (n,)."""
        if isinstance(other, Polytope):
            return self._minkowski_sum(other)
        if isinstance(other, Ellipsoid):
            return NotImplemented
        return self._translate(other)

    def __radd__(self, other: Any) -> Polytope:
        """``x + P`` translation by a vector (n,)."""
        if isinstance(other, (Polytope, Ellipsoid)):
            return NotImplemented
        return self._translate(other)

    def __sub__(self, other: Any) -> Polytope:
        """``P - Q`` Pontryagin difference (Q a Polytope or Ellipsoid), ``P - x`` translation by -x."""
        if isinstance(other, (Polytope, Ellipsoid)):
            return self._pontryagin_difference(other)
        return self._translate(-_as_float_array(other, "x"))

    def __rsub__(self, other: Any) -> Polytope:
        """``x - P`` = {x - p : p in P} for a vector x (n,)."""
        if isinstance(other, (Polytope, Ellipsoid)):
            return NotImplemented
        return (-self)._translate(other)

    def __neg__(self) -> Polytope:
        """``-P`` = {-x : x in P}."""
        return Polytope(-self._A, self._b)

    def __and__(self, other: Any) -> Polytope:
        """``P & Q`` intersection."""
        if not isinstance(other, Polytope):
            return NotImplemented
        self._check_same_dim(other, "intersection")
        return Polytope(np.vstack([self._A, other._A]), np.concatenate([self._b, other._b]))

    def __mul__(self, alpha: Any) -> Polytope:
        """``P * alpha`` = {alpha x : x in P} for a real scalar alpha."""
        if isinstance(alpha, (bool, np.bool_)) or not isinstance(alpha, Real):
            return NotImplemented
        a = float(alpha)
        if not np.isfinite(a):
            raise ValueError(f"alpha must be finite, got {alpha}")
        if a > 0:
            return Polytope(self._A, a * self._b)
        if a < 0:
            return Polytope(-self._A, -a * self._b)
        if self.is_empty():
            return Polytope.empty(self.dim)
        return Polytope.box(np.zeros(self.dim), np.zeros(self.dim))

    def __rmul__(self, alpha: Any) -> Polytope:
        """``alpha * P`` = {alpha x : x in P}."""
        return self.__mul__(alpha)

    def __rmatmul__(self, M: Any) -> Polytope:
        """``M @ P`` = {M x : x in P} for M of shape (p, n).

        Exact in every case: an invertible square M maps the rows (A M^-1 y <= b); p = 1 gives the
        interval [-h_P(-M), h_P(M)] (also for unbounded P); otherwise the hull of the mapped vertices
        (P bounded).
        """
        if isinstance(M, (Polytope, Ellipsoid)):
            return NotImplemented
        M_arr = _as_float_array(M, "M")
        n = self.dim
        if M_arr.ndim != 2 or M_arr.shape[1] != n or M_arr.shape[0] < 1:
            raise ValueError(f"M must have shape (p, {n}) to map this polytope, got {M_arr.shape}")
        _check_finite(M_arr, "M")
        p = M_arr.shape[0]
        if p == n and np.linalg.cond(M_arr) < INVERTIBLE_COND:
            if self.n_constraints == 0:
                return Polytope(self._A, self._b)
            A_new = np.linalg.solve(M_arr.T, self._A.T).T
            nonzero = np.linalg.norm(A_new, axis=1) > 0
            An, bn = _snap_rows(A_new[nonzero], self._b[nonzero])
            return Polytope(np.vstack([An, A_new[~nonzero]]), np.concatenate([bn, self._b[~nonzero]]))
        if self.is_empty():
            return Polytope.empty(p)
        if p == 1:
            hi = self.support(M_arr[0])
            lo = -self.support(-M_arr[0])
            return Polytope.box([lo], [hi])
        if not self.is_bounded():
            raise ValueError("M @ P with a singular or non-square M needs a bounded polytope")
        return Polytope.from_vertices(self.vertices() @ M_arr.T)

    def __repr__(self) -> str:
        if self._box is not None and not self._box.empty:
            fmt = {"float_kind": lambda v: f"{v:.4g}"}
            lo = np.array2string(self._box.lo + 0.0, separator=", ", formatter=fmt)  # + 0.0 drops "-0"
            hi = np.array2string(self._box.hi + 0.0, separator=", ", formatter=fmt)
            return f"Polytope.box(lo={lo}, hi={hi})"
        state = ", empty" if self._empty else ""
        return f"Polytope(dim={self.dim}, n_constraints={self.n_constraints}{state})"
