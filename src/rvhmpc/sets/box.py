"""Closed forms for boxes: polytopes whose every row has a single non-zero entry.

The tube's constraint sets X and U and the disturbance set W are boxes, so these forms serve most
supports and Pontryagin differences of the landing problem without an LP.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
from numpy.typing import NDArray

from rvhmpc.sets.hrep import HRep
from rvhmpc.sets.tolerances import EMPTY_BOX_TOL

__all__ = ["Box", "box_hrep", "box_support", "box_vertices", "box_volume", "detect_box"]


@dataclass(frozen=True)
class Box:
    """Closed-form data of an axis-aligned polytope {x : lo <= x <= hi}.

    Attributes
    ----------
    lo, hi : (n,) ndarray, read-only
        Bounds, -inf / +inf where a side is unconstrained.
    empty : bool
        True if no x satisfies the rows (a crossed interval or an infeasible zero row).
    """

    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    empty: bool


def detect_box(A: NDArray[np.float64], b: NDArray[np.float64]) -> Box | None:
    """Box data of {x : A x <= b} if every row of ``A`` has at most one non-zero entry, else None.

    Parameters
    ----------
    A : (m, n) ndarray
    b : (m,) ndarray

    Notes
    -----
    An interval crossed by at most ``EMPTY_BOX_TOL`` (relative), the rounding of a degenerate interval,
    becomes its midpoint rather than an empty set.
    """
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
        else:
            mid = 0.5 * (lo[crossed] + hi[crossed])
            lo[crossed] = mid
            hi[crossed] = mid
    lo.setflags(write=False)
    hi.setflags(write=False)
    return Box(lo=lo, hi=hi, empty=empty)


def box_hrep(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> HRep:
    """Rows of {x : lo <= x <= hi}: +e_j x <= hi_j for finite hi_j, then -e_j x <= -lo_j for finite lo_j.

    Parameters
    ----------
    lo, hi : (n,) ndarray
        Valid bounds (see :func:`rvhmpc.sets.checks.check_box_bounds`).
    """
    eye = np.eye(lo.shape[0])
    up = np.isfinite(hi)
    down = np.isfinite(lo)
    return HRep(np.vstack([eye[up], -eye[down]]), np.concatenate([hi[up], -lo[down]]))


def box_support(box: Box, D: NDArray[np.float64]) -> NDArray[np.float64]:
    """Support h(d) = sum_j max(d_j lo_j, d_j hi_j), with 0 for d_j = 0 even on an infinite side.

    Parameters
    ----------
    box : Box
    D : (k, n) ndarray
        Directions.

    Returns
    -------
    (k,) ndarray
        +inf where the box is unbounded along d, -inf everywhere for an empty box.
    """
    if box.empty:
        return np.full(D.shape[0], -np.inf)
    with np.errstate(invalid="ignore"):
        terms = np.where(D > 0, D * box.hi, np.where(D < 0, D * box.lo, 0.0))
    return terms.sum(axis=1)


def box_vertices(box: Box) -> NDArray[np.float64]:
    """Corners of a bounded, non-empty box (a flat side gives one coordinate value, not two).

    Returns
    -------
    (v, n) ndarray
        ``v = prod_j (1 if lo_j == hi_j else 2)`` corners, in lexicographic order of (lo, hi) choices.
    """
    axes = [np.unique([lo, hi]) for lo, hi in zip(box.lo, box.hi)]
    return np.array(list(product(*axes)), dtype=float).reshape(-1, box.lo.shape[0])


def box_volume(box: Box) -> float:
    """Lebesgue measure prod_j (hi_j - lo_j): 0 if empty or flat (even if unbounded), +inf if unbounded."""
    widths = box.hi - box.lo
    if box.empty or np.any(widths == 0.0):
        return 0.0
    return float(np.prod(widths))
