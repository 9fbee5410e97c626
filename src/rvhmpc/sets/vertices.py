"""From half-spaces to points: the vertices of a bounded polytope {x : A x <= b}.

Two exact algorithms, for the sets of this project (n = 1..3, tens of rows):

1. A full-dimensional polytope (positive Chebyshev radius) is dualised about its Chebyshev center and
   hulled by qhull's half-space intersection (Quickhull: Barber, Dobkin and Huhdanpaa, ACM TOMS 22(4),
   1996); the result is accepted only if every point satisfies every row.
2. Otherwise (a flat polytope such as W = {0} x {0} x [-0.1, 0.1] tilted, or when qhull fails) every
   subset of n rows is solved as a basis: a vertex is exactly a feasible point where n linearly
   independent rows are active, so the basic feasible solutions are the vertices (the brute-force
   enumeration; cost C(m, n), with redundant rows dropped first when that exceeds ``MAX_VERTEX_BASES``).
"""

from __future__ import annotations

import logging
import math
from itertools import combinations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from rvhmpc.sets.chebyshev import ChebyshevBall
from rvhmpc.sets.hrep import HRep, irredundant_rows
from rvhmpc.sets.tolerances import (
    BASIS_DET_TOL,
    FULL_DIM_TOL,
    MAX_VERTEX_BASES,
    VERTEX_FEAS_TOL,
    VERTEX_MERGE_TOL,
)

__all__ = ["enumerate_vertices", "halfspace_vertices", "order_ccw", "polytope_vertices", "unique_points"]

logger = logging.getLogger(__name__)


def unique_points(V: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
    """Merge points closer than ``tol`` in the max-norm, greedily in row order (the first one stays).

    Parameters
    ----------
    V : (k, n) ndarray
    tol : float

    Returns
    -------
    (k', n) ndarray
    """
    kept: list[NDArray[np.float64]] = []
    for v in V:
        if not any(np.max(np.abs(v - w)) <= tol for w in kept):
            kept.append(v)
    return np.array(kept, dtype=float).reshape(-1, V.shape[1])


def order_ccw(V: NDArray[np.float64]) -> NDArray[np.float64]:
    """Order 2-D points (k, 2) counter-clockwise by their angle about the centroid (from -pi)."""
    if V.shape[0] < 3:
        return V
    c = V.mean(axis=0)
    angles = np.arctan2(V[:, 1] - c[1], V[:, 0] - c[0])
    return V[np.argsort(angles, kind="stable")]


def enumerate_vertices(H: HRep, scale: float) -> NDArray[np.float64]:
    """All basic feasible solutions of {x : A x <= b}: the vertices of a bounded polytope.

    Exact also for flat (lower-dimensional) polytopes, where half-space intersection needs an interior
    point that does not exist.

    Parameters
    ----------
    H : HRep
        Unit-normalised rows (m, n) of a bounded set.
    scale : float
        Size of the set (its largest |coordinate|, at least 1) for the relative tolerances.

    Returns
    -------
    (v, n) ndarray
        Distinct vertices (merged within ``VERTEX_MERGE_TOL * scale``); (0, n) if no n rows are
        independent.
    """
    m, n = H.A.shape
    bases = np.array(list(combinations(range(m), n)), dtype=np.intp).reshape(-1, n)
    A_sub = H.A[bases]
    b_sub = H.b[bases]
    regular = np.abs(np.linalg.det(A_sub)) > BASIS_DET_TOL
    if not np.any(regular):
        return np.zeros((0, n))
    X = np.linalg.solve(A_sub[regular], b_sub[regular][..., None])[..., 0]
    feasible = np.all(X @ H.A.T <= H.b + VERTEX_FEAS_TOL * scale, axis=1)
    return unique_points(X[feasible], VERTEX_MERGE_TOL * scale)


def halfspace_vertices(H: HRep, interior: NDArray[np.float64], scale: float) -> NDArray[np.float64] | None:
    """Vertices by qhull's half-space intersection about a strictly interior point.

    Parameters
    ----------
    H : HRep
        Unit-normalised rows (m, n) of a bounded, full-dimensional set.
    interior : (n,) ndarray
        A point strictly inside (the Chebyshev center).
    scale : float
        Size of the set, for the relative tolerances.

    Returns
    -------
    (v, n) ndarray or None
        The hull's extreme points; None if qhull fails, returns fewer than n + 1 points, or a point
        violates a row by more than 100 ``VERTEX_FEAS_TOL * scale`` (then enumerate instead).
    """
    n = H.A.shape[1]
    try:
        hs = HalfspaceIntersection(np.hstack([H.A, -H.b[:, None]]), np.asarray(interior, dtype=float))
        V = unique_points(hs.intersections, VERTEX_MERGE_TOL * scale)
        V = V[ConvexHull(V).vertices]
    except (QhullError, ValueError) as exc:
        logger.debug("half-space intersection failed (%s); enumerating vertices instead", exc)
        return None
    if V.shape[0] < n + 1 or np.any(V @ H.A.T > H.b + VERTEX_FEAS_TOL * scale * 1e2):
        logger.debug("half-space intersection gave an inexact vertex set; enumerating instead")
        return None
    return V


def polytope_vertices(H: HRep, ball: ChebyshevBall, scale: float) -> NDArray[np.float64]:
    """Vertices of a bounded, non-empty polytope: half-space intersection, else enumeration.

    Parameters
    ----------
    H : HRep
        Unit-normalised rows (m, n).
    ball : ChebyshevBall
        The set's Chebyshev ball; a radius above ``FULL_DIM_TOL * scale`` marks it full-dimensional.
    scale : float
        Size of the set, for the relative tolerances.

    Returns
    -------
    (v, n) ndarray
        Unordered.
    """
    n = H.dim
    if ball.radius > FULL_DIM_TOL * scale:
        V = halfspace_vertices(H, ball.center, scale)
        if V is not None:
            return V
    if math.comb(H.A.shape[0], n) > MAX_VERTEX_BASES:
        rows = irredundant_rows(H.A, H.b)
        H = HRep(H.A[rows], H.b[rows])
    return enumerate_vertices(H, scale)
