"""Outer approximation of the minimal RPI set (Rakovic, Kerrigan, Kouramas and Mayne, 2005).

For e+ = Phi e + w with 0 in int W, the minimal RPI set is F_inf = sum_{i>=0} Phi^i W. The method:
1. find the smallest s with Phi^s W subset of alpha W for the target alpha (``mrpi_epsilon``), where
   alpha(s) = max_j h_W((Phi^s)' f_j) / g_j for W = {w : f_j w <= g_j};
2. then F_inf is contained in (1 - alpha)^{-1} F_s, F_s = sum_{i<s} Phi^i W, whose support function is
   h(d) = (1 - alpha)^{-1} sum_{i<s} h_W((Phi^i)' d).
We evaluate that support in a set of directions D (the tube's own facet normals), giving the outer
polytope {e : D e <= h(D)}. A lower-dimensional W (the paper's bounds have zero entries) has no interior:
it is first replaced by the full-dimensional superset G Box(max(w_max, delta)), which keeps the result
an outer approximation of the minimal RPI set of the original W.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.tube.disturbance import BoxImage

__all__ = ["MRPIOuter", "mrpi_outer"]

#: Inflation of zero-width disturbance entries, relative to the largest entry.
DEGENERATE_INFLATION = 1e-3
#: Give up beyond this many terms.
MAX_TERMS = 5000


@dataclass(frozen=True)
class MRPIOuter:
    """Outer approximation {e : D e <= h} of the minimal RPI set.

    Attributes
    ----------
    D : (p, n) ndarray
    h : (p,) ndarray
    s : int
        Number of terms of F_s.
    alpha : float
    """

    D: NDArray[np.float64]
    h: NDArray[np.float64]
    s: int
    alpha: float


def mrpi_outer(Phi: NDArray[np.float64], W: BoxImage, D: NDArray[np.float64], epsilon: float) -> MRPIOuter:
    """Rakovic et al. (2005) outer approximation evaluated in the directions ``D``.

    Parameters
    ----------
    Phi : (n, n) ndarray
        Schur-stable closed-loop matrix.
    W : BoxImage
        Disturbance set G Box(w_max).
    D : (p, n) ndarray
        Directions in which the support is evaluated.
    epsilon : float
        Target alpha in (0, 1).
    """
    wmax = float(np.max(W.w_max))
    if wmax == 0.0:
        return MRPIOuter(D=D, h=np.zeros(len(D)), s=0, alpha=0.0)
    Wf = W.inflated(DEGENERATE_INFLATION * wmax) if np.any(W.w_max == 0) else W
    Gi = np.linalg.inv(Wf.G)
    F = np.vstack([Gi, -Gi])  # W = {w : F w <= g}
    g = np.concatenate([Wf.w_max, Wf.w_max])
    n = Phi.shape[0]
    Phi_s = np.eye(n)
    total = np.zeros(len(D))
    for s in range(1, MAX_TERMS + 1):
        total += Wf.support(D @ Phi_s)
        Phi_s = Phi_s @ Phi
        alpha = float(np.max(Wf.support(F @ Phi_s) / g))
        if alpha <= epsilon:
            return MRPIOuter(D=D, h=total / (1.0 - alpha), s=s, alpha=alpha)
    raise RuntimeError(f"mrpi_outer: alpha did not reach {epsilon} in {MAX_TERMS} terms")
