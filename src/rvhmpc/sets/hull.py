"""From points to half-spaces: convex hulls (qhull), their affine rank and their volume.

Full-dimensional hulls come from qhull's Quickhull (Barber, Dobkin and Huhdanpaa, ACM TOMS 22(4), 1996).
Points spanning an affine subspace of dimension r < n are hulled inside it: the facets of the
r-dimensional hull are lifted back to R^n and two inequalities per missing direction pin the subspace.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from rvhmpc.sets.box import box_hrep
from rvhmpc.sets.hrep import HRep, merge_rows, snap_rows
from rvhmpc.sets.tolerances import AFFINE_RANK_TOL

__all__ = ["affine_rank", "hull_facets", "hull_hrep", "hull_volume"]


def affine_rank(V: NDArray[np.float64]) -> int:
    """Dimension of the affine hull of the rows of ``V``.

    Parameters
    ----------
    V : (k, n) ndarray

    Returns
    -------
    int
        Number of singular values of the centred points above ``AFFINE_RANK_TOL`` times their largest
        coordinate (at least 1); 0 for a single point.
    """
    if V.shape[0] <= 1:
        return 0
    s = np.linalg.svd(V - V.mean(axis=0), compute_uv=False)
    scale = max(1.0, float(np.max(np.abs(V))))
    return int(np.sum(s > AFFINE_RANK_TOL * scale))


def hull_facets(V: NDArray[np.float64]) -> HRep:
    """Facet half-spaces of the full-dimensional hull of ``V`` (k, n) with n >= 2 (qhull).

    The rows are qhull's unit outward normals; coplanar facets of a triangulated face repeat a row.

    Raises
    ------
    ValueError
        Naming ``V`` if qhull fails.
    """
    try:
        hull = ConvexHull(V)
    except QhullError as exc:
        raise ValueError(f"V: qhull could not build the hull of {V.shape[0]} points: {exc}") from exc
    return HRep(hull.equations[:, :-1], -hull.equations[:, -1])


def hull_hrep(V: NDArray[np.float64]) -> HRep:
    """H-representation of conv(V), exact for points of any affine rank.

    Parameters
    ----------
    V : (k, n) ndarray
        Finite points (rows), k >= 1; they need not be extreme.

    Returns
    -------
    HRep
        Unit rows, one per facet (repeated qhull facets merged). In 1-D, or for a single point, the rows
        of the bounding box. For points of affine rank r < n: the r-dimensional hull's facets in the
        points' own affine coordinates, plus c' <= a' x <= c' for each of the n - r normal directions a.
    """
    n = V.shape[1]
    if n == 1:
        return box_hrep(V.min(axis=0), V.max(axis=0))
    rank = affine_rank(V)
    if rank == 0:
        c = V.mean(axis=0)
        return box_hrep(c, c)
    if rank == n:
        H = hull_facets(V)
    else:
        H = _flat_hull(V, rank)
    S = snap_rows(H.A, H.b)
    keep = merge_rows(S.A, S.b, keep="max")
    return HRep(S.A[keep], S.b[keep])


def _flat_hull(V: NDArray[np.float64], rank: int) -> HRep:
    """Rows of the hull of points (k, n) that span an affine subspace of dimension 1 <= rank < n."""
    c = V.mean(axis=0)
    _, _, Vt = np.linalg.svd(V - c)
    basis = Vt[:rank].T  # (n, r): directions the points span
    normal = Vt[rank:].T  # (n, n - r): directions they do not
    Y = (V - c) @ basis
    if rank == 1:
        Hy = HRep(np.array([[1.0], [-1.0]]), np.array([Y.max(), -Y.min()]))
    else:
        Hy = hull_facets(Y)
    A_in = Hy.A @ basis.T
    b_in = Hy.b + A_in @ c
    A_eq = normal.T
    b_eq = A_eq @ c
    return HRep(np.vstack([A_in, A_eq, -A_eq]), np.concatenate([b_in, b_eq, -b_eq]))


def hull_volume(V: NDArray[np.float64]) -> float:
    """Volume of conv(V) for points ``V`` (k, n): 0 if they span less than R^n, else qhull's volume."""
    if affine_rank(V) < V.shape[1]:
        return 0.0
    return float(ConvexHull(V).volume)
