"""The set algebra of tube MPC on H-polytopes: Minkowski sum, Pontryagin difference, linear images.

Each function returns the rows (:class:`~rvhmpc.sets.hrep.HRep`) of a new set and leaves its operands
untouched; :class:`~rvhmpc.sets.Polytope` turns them into its operators ``P + Q``, ``P - Q``, ``M @ P``,
``P & Q``, ``a * P`` and ``-P``. The definitions are those of Sec. II of the paper,
P + Q = {p + q : p in P, q in Q} and P - Q = {x : {x} + Q subset P}, used for the tube x in {z} + E
(eq. 7b), the tightened constraints X - E and U - K E (eq. 7d-e) and the invariance test
(A + B K) E + W subset E.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.sets.box import box_hrep
from rvhmpc.sets.checks import as_float_array, check_finite
from rvhmpc.sets.hrep import HRep, merge_rows, normalize_rows, snap_rows
from rvhmpc.sets.hull import hull_hrep
from rvhmpc.sets.tolerances import INVERTIBLE_COND

__all__ = [
    "ConvexSet",
    "HPolytope",
    "check_same_dim",
    "intersection",
    "linear_image",
    "minkowski_sum",
    "pontryagin_difference",
    "reflection",
    "scaling",
    "translation",
]


class ConvexSet(Protocol):
    """A convex set known through its support function (a polytope or an ellipsoid)."""

    @property
    def dim(self) -> int: ...

    def support(self, d: ArrayLike) -> float | NDArray[np.float64]: ...


class HPolytope(ConvexSet, Protocol):
    """What the set algebra reads of an H-polytope {x : A x <= b}."""

    @property
    def A(self) -> NDArray[np.float64]: ...

    @property
    def b(self) -> NDArray[np.float64]: ...

    @property
    def n_constraints(self) -> int: ...

    @property
    def is_box(self) -> bool: ...

    def is_empty(self) -> bool: ...

    def is_bounded(self) -> bool: ...

    def bounding_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

    def vertices(self) -> NDArray[np.float64]: ...


def check_same_dim(P: ConvexSet, Q: ConvexSet, op: str) -> None:
    """Raise a ValueError naming the operation ``op`` if P and Q live in different dimensions."""
    if Q.dim != P.dim:
        raise ValueError(f"{op}: dimensions differ ({P.dim} and {Q.dim})")


def translation(P: HPolytope, x: ArrayLike) -> HRep:
    """P + x = {p + x : p in P} = {y : A y <= b + A x}.

    Parameters
    ----------
    P : HPolytope
    x : (n,) array_like
        Finite offset.
    """
    t = as_float_array(x, "x")
    if t.shape != (P.dim,):
        raise ValueError(f"x must have shape ({P.dim},) to translate the polytope, got {t.shape}")
    check_finite(t, "x")
    return HRep(P.A, P.b + P.A @ t)


def reflection(P: HPolytope) -> HRep:
    """-P = {-p : p in P} = {y : -A y <= b}."""
    return HRep(-P.A, P.b)


def intersection(P: HPolytope, Q: HPolytope) -> HRep:
    """P & Q: the rows of both."""
    check_same_dim(P, Q, "intersection")
    return HRep(np.vstack([P.A, Q.A]), np.concatenate([P.b, Q.b]))


def scaling(P: HPolytope, alpha: float) -> HRep:
    """alpha P = {alpha p : p in P} for a real alpha (0 P is the origin, or empty if P is)."""
    if not np.isfinite(alpha):
        raise ValueError(f"alpha must be finite, got {alpha}")
    if alpha > 0:
        return HRep(P.A, alpha * P.b)
    if alpha < 0:
        return HRep(-P.A, -alpha * P.b)
    if P.is_empty():
        return HRep.empty(P.dim)
    return box_hrep(np.zeros(P.dim), np.zeros(P.dim))


def minkowski_sum(P: HPolytope, Q: HPolytope) -> HRep:
    """P + Q = {p + q : p in P, q in Q} (Sec. II), exact.

    * two boxes: lo_P + lo_Q <= x <= hi_P + hi_Q (also unbounded);
    * n <= 2: every edge normal of P + Q is an edge normal of P or of Q (the slope-merge of convex
      polygons, de Berg et al., *Computational Geometry*, 3rd ed., Sec. 13.3), so the rows
      d . x <= h_P(d) + h_Q(d) over the normals d of both are exact (also unbounded);
    * n >= 3: the hull of the pairwise vertex sums (both bounded).

    Raises
    ------
    ValueError
        If the dimensions differ.
    NotImplementedError
        In dimension >= 3 with an unbounded operand that is not a box.
    """
    check_same_dim(P, Q, "Minkowski sum")
    n = P.dim
    if P.is_empty() or Q.is_empty():
        return HRep.empty(n)
    if P.is_box and Q.is_box:
        (lo_p, hi_p), (lo_q, hi_q) = P.bounding_box(), Q.bounding_box()
        return box_hrep(lo_p + lo_q, hi_p + hi_q)
    if n <= 2:
        D = np.vstack([normalize_rows(P.A, P.b).A, normalize_rows(Q.A, Q.b).A])
        D = D[merge_rows(D, np.zeros(D.shape[0]), keep="min")]
        h = np.asarray(P.support(D)) + np.asarray(Q.support(D))
        finite = np.isfinite(h)
        return HRep(D[finite], h[finite])
    if P.is_bounded() and Q.is_bounded():
        Vp, Vq = P.vertices(), Q.vertices()
        return hull_hrep((Vp[:, None, :] + Vq[None, :, :]).reshape(-1, n))
    raise NotImplementedError("Minkowski sum in dimension >= 3 needs both operands bounded, or both boxes")


def pontryagin_difference(P: HPolytope, Q: ConvexSet) -> HRep:
    """P - Q = {x : {x} + Q subset P} = {x : A_i x <= b_i - h_Q(A_i)} (Sec. II), exact.

    The row-wise form is that of Kolmanovsky and Gilbert, *Theory and computation of disturbance
    invariant sets for discrete-time linear systems*, Math. Probl. Eng. 4, 1998. ``Q`` may be any set with
    a support function (a polytope or an ellipsoid). An unbounded ``Q`` along some A_i leaves nothing;
    an empty ``Q`` leaves the whole space.

    Raises
    ------
    ValueError
        If the dimensions differ.
    """
    check_same_dim(P, Q, "Pontryagin difference")
    if P.n_constraints == 0:
        return HRep(P.A, P.b)
    h = np.asarray(Q.support(P.A), dtype=float)
    if np.any(h == np.inf):
        return HRep.empty(P.dim)
    b_new = P.b - h
    keep = np.isfinite(b_new)  # Q empty gives +inf rows: P - {} is the whole space
    return HRep(P.A[keep], b_new[keep])


def linear_image(M: ArrayLike, P: HPolytope) -> HRep:
    """M P = {M x : x in P} for M of shape (p, n), exact.

    * square M with condition number below ``INVERTIBLE_COND``: {y : A M^-1 y <= b} (rows snapped so
      that a box mapped by a signed permutation stays a box);
    * p = 1: the interval [-h_P(-M), h_P(M)] (also for unbounded P);
    * otherwise the hull of the mapped vertices (P bounded).

    Raises
    ------
    ValueError
        If ``M`` is not a finite (p, n) array, or if P is unbounded and M neither invertible nor a row.
    """
    M_arr = as_float_array(M, "M")
    n = P.dim
    if M_arr.ndim != 2 or M_arr.shape[1] != n or M_arr.shape[0] < 1:
        raise ValueError(f"M must have shape (p, {n}) to map this polytope, got {M_arr.shape}")
    check_finite(M_arr, "M")
    p = M_arr.shape[0]
    if p == n and np.linalg.cond(M_arr) < INVERTIBLE_COND:
        return _invertible_image(M_arr, P)
    if P.is_empty():
        return HRep.empty(p)
    if p == 1:
        hi = float(P.support(M_arr[0]))
        lo = -float(P.support(-M_arr[0]))
        return box_hrep(np.array([lo]), np.array([hi]))
    if not P.is_bounded():
        raise ValueError("M @ P with a singular or non-square M needs a bounded polytope")
    return hull_hrep(P.vertices() @ M_arr.T)


def _invertible_image(M: NDArray[np.float64], P: HPolytope) -> HRep:
    """{y : A M^-1 y <= b} for an invertible (n, n) M; rows that map to zero are kept as they are."""
    if P.n_constraints == 0:
        return HRep(P.A, P.b)
    A_new = np.linalg.solve(M.T, P.A.T).T
    nonzero = np.linalg.norm(A_new, axis=1) > 0
    S = snap_rows(A_new[nonzero], P.b[nonzero])
    return HRep(np.vstack([S.A, A_new[~nonzero]]), np.concatenate([S.b, P.b[~nonzero]]))
