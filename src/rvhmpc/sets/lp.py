"""The one linear program of the set algebra: max c.x s.t. A x <= b, x free (HiGHS)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

__all__ = ["LPSolution", "LPStatus", "maximize"]


class LPStatus(Enum):
    """Outcome of a linear program."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"


@dataclass(frozen=True)
class LPSolution:
    """Result of :func:`maximize`.

    Attributes
    ----------
    status : LPStatus
    value : float
        Optimal value; +inf if unbounded, -inf if infeasible.
    x : (n,) ndarray or None
        A maximiser when ``status`` is OPTIMAL, else None.
    """

    status: LPStatus
    value: float
    x: NDArray[np.float64] | None


def maximize(c: NDArray[np.float64], A: NDArray[np.float64], b: NDArray[np.float64]) -> LPSolution:
    """Solve max c.x s.t. A x <= b with x free, by HiGHS (dual simplex / IPM as HiGHS chooses).

    Parameters
    ----------
    c : (n,) ndarray
        Objective.
    A : (m, n) ndarray
        Constraint normals; ``m = 0`` is the unconstrained problem.
    b : (m,) ndarray
        Constraint offsets.

    Returns
    -------
    LPSolution

    Raises
    ------
    RuntimeError
        If HiGHS fails for another reason than infeasibility or unboundedness.

    Notes
    -----
    When HiGHS's presolve reports "infeasible or unbounded" (status 4), a second LP with a zero objective
    decides feasibility, and so which of the two it is.
    """
    n = c.shape[0]
    if A.shape[0] == 0:
        if not np.any(c):
            return LPSolution(LPStatus.OPTIMAL, 0.0, np.zeros(n))
        return LPSolution(LPStatus.UNBOUNDED, np.inf, None)
    res = linprog(-c, A_ub=A, b_ub=b, bounds=(None, None), method="highs")
    if res.status == 0:
        return LPSolution(LPStatus.OPTIMAL, float(-res.fun), np.asarray(res.x, dtype=float))
    if res.status == 2:
        return LPSolution(LPStatus.INFEASIBLE, -np.inf, None)
    if res.status == 3:
        return LPSolution(LPStatus.UNBOUNDED, np.inf, None)
    if res.status == 4 and "unbounded" in str(res.message).lower():
        feas = linprog(np.zeros(n), A_ub=A, b_ub=b, bounds=(None, None), method="highs")
        if feas.status == 2:
            return LPSolution(LPStatus.INFEASIBLE, -np.inf, None)
        if feas.status == 0:
            return LPSolution(LPStatus.UNBOUNDED, np.inf, None)
    raise RuntimeError(f"HiGHS failed on a support LP: {res.message}")
