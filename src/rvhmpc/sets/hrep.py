"""Half-space data {x : A x <= b} and the operations on its rows: normalise, snap, merge, drop redundant.

:class:`HRep` is the plain carrier the set-algebra functions return; :class:`~rvhmpc.sets.Polytope`
validates it and adds the queries.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.sets.lp import LPStatus, maximize
from rvhmpc.sets.tolerances import FACET_MERGE_TOL, REDUNDANCY_TOL, SNAP_TOL

__all__ = ["HRep", "has_infeasible_zero_row", "irredundant_rows", "merge_rows", "normalize_rows", "snap_rows"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class HRep:
    """Half-spaces {x : A x <= b}, unvalidated.

    Attributes
    ----------
    A : (m, n) ndarray
        Constraint normals.
    b : (m,) ndarray
        Constraint offsets.
    """

    A: NDArray[np.float64]
    b: NDArray[np.float64]

    @property
    def dim(self) -> int:
        """Dimension n of the ambient space."""
        return int(self.A.shape[1])

    @classmethod
    def empty(cls, dim: int) -> HRep:
        """The empty set of R^dim as the single row 0 . x <= -1."""
        return cls(np.zeros((1, dim)), np.array([-1.0]))

    @classmethod
    def whole(cls, dim: int) -> HRep:
        """R^dim, with no rows."""
        return cls(np.zeros((0, dim)), np.zeros(0))


def has_infeasible_zero_row(A: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """True if a zero row of ``A`` reads 0 <= b_i with b_i < 0 (the set is then empty).

    Parameters
    ----------
    A : (m, n) ndarray
    b : (m,) ndarray
    """
    zero = np.linalg.norm(A, axis=1) == 0.0
    return bool(np.any(b[zero] < 0.0))


def normalize_rows(A: NDArray[np.float64], b: NDArray[np.float64]) -> HRep:
    """Scale every row to a unit normal and drop zero rows (see :func:`has_infeasible_zero_row`).

    Parameters
    ----------
    A : (m, n) ndarray
    b : (m,) ndarray

    Returns
    -------
    HRep
        ``m' <= m`` rows with ||A_i|| = 1 and b_i scaled alike: the same set, unless a dropped zero
        row was infeasible.
    """
    norms = np.linalg.norm(A, axis=1)
    keep = norms != 0.0
    return HRep(A[keep] / norms[keep, None], b[keep] / norms[keep])


def snap_rows(A: NDArray[np.float64], b: NDArray[np.float64]) -> HRep:
    """Unit-normalise rows, round entries below ``SNAP_TOL`` to zero and renormalise.

    The rounding keeps rows that are axis-aligned up to floating-point noise (e.g. a box mapped by a
    rotation by 90 deg) recognisable as box rows.

    Parameters
    ----------
    A : (m, n) ndarray
        No zero rows.
    b : (m,) ndarray
    """
    H = normalize_rows(A, b)
    An = np.where(np.abs(H.A) < SNAP_TOL, 0.0, H.A)
    norms = np.linalg.norm(An, axis=1)
    return HRep(An / norms[:, None], H.b / norms)


def merge_rows(An: NDArray[np.float64], bn: NDArray[np.float64], keep: str) -> NDArray[np.intp]:
    """Pick one row of each group of (near-)parallel unit rows.

    Parameters
    ----------
    An : (m, n) ndarray
        Unit-normalised rows.
    bn : (m,) ndarray
    keep : {"min", "max"}
        Keep the smallest offset of a group (the tightest half-space: the same set) or the largest (the
        loosest: for hull facets that qhull repeats with rounding noise).

    Returns
    -------
    (m',) ndarray of int
        Indices of the kept rows, in their first-seen order.
    """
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


def irredundant_rows(An: NDArray[np.float64], bn: NDArray[np.float64]) -> NDArray[np.intp]:
    """Rows of a non-empty {x : An x <= bn} that no other kept row implies (one LP per row).

    Parallel duplicates are merged first (:func:`merge_rows`, tightest kept). Then row i is redundant
    when max An_i x over the other kept rows, with row i relaxed to bn_i + 1 to keep the LP bounded,
    stays within ``REDUNDANCY_TOL`` of bn_i: the classical LP redundancy test (as in K. Fukuda,
    *Frequently Asked Questions in Polyhedral Computation*, ETH Zurich, on redundancy removal). Rows are
    tested in order and removed as found, so of two rows that imply each other one is kept.

    Parameters
    ----------
    An : (m, n) ndarray
        Unit-normalised rows of a non-empty set.
    bn : (m,) ndarray

    Returns
    -------
    (m',) ndarray of int
        Indices of the kept rows, in the order :func:`merge_rows` returns them.
    """
    cand = merge_rows(An, bn, keep="min")
    keep = list(cand)
    for i in cand:
        others = [j for j in keep if j != i]
        A_lp = np.vstack([An[others], An[i][None, :]])
        b_lp = np.concatenate([bn[others], [bn[i] + 1.0]])
        sol = maximize(An[i], A_lp, b_lp)
        if sol.status is LPStatus.OPTIMAL and sol.value <= bn[i] + REDUNDANCY_TOL * (1.0 + abs(bn[i])):
            keep.remove(i)
    logger.debug("irredundant_rows: kept %d of %d rows", len(keep), An.shape[0])
    return np.array(keep, dtype=np.intp)
