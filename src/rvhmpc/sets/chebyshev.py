"""The Chebyshev ball: the largest Euclidean ball inside a polytope, one LP.

For unit rows a_i the ball {c + r u : ||u|| <= 1} lies in {x : a_i x <= b_i} iff a_i c + r <= b_i, so
the center and radius solve max r s.t. A c + r 1 <= b, r >= 0 (Boyd and Vandenberghe, *Convex
Optimization*, 2004, Sec. 8.5.1). The center is the interior point from which qhull intersects the
half-spaces (:mod:`rvhmpc.sets.vertices`), and a zero radius tells a flat polytope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.sets.hrep import HRep
from rvhmpc.sets.lp import LPStatus, maximize

__all__ = ["ChebyshevBall", "chebyshev_ball"]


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


def chebyshev_ball(H: HRep) -> ChebyshevBall:
    """Chebyshev ball of {x : A x <= b} for unit-normalised rows.

    Parameters
    ----------
    H : HRep
        Unit rows (see :func:`rvhmpc.sets.hrep.normalize_rows`) of a non-empty set.

    Returns
    -------
    ChebyshevBall
        ``center`` read-only, ``radius >= 0``.

    Raises
    ------
    ValueError
        If ``H`` has no rows (the whole space), contains balls of every radius (e.g. a half-space) or is
        empty.
    """
    m, n = H.A.shape
    if m == 0:
        raise ValueError("the polytope is the whole space; its Chebyshev radius is unbounded")
    c = np.zeros(n + 1)
    c[-1] = 1.0
    A_lp = np.vstack([np.hstack([H.A, np.ones((m, 1))]), -c[None, :]])  # last row: -r <= 0
    b_lp = np.concatenate([H.b, [0.0]])
    sol = maximize(c, A_lp, b_lp)
    if sol.status is LPStatus.UNBOUNDED:
        raise ValueError("the polytope contains balls of every radius; its Chebyshev center is undefined")
    if sol.status is LPStatus.INFEASIBLE or sol.x is None:
        raise ValueError("the polytope is empty and has no Chebyshev center")
    center = sol.x[:n].copy()
    center.setflags(write=False)
    return ChebyshevBall(center=center, radius=max(0.0, sol.value))
