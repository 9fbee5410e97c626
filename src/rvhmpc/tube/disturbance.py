"""The discrete disturbance set W_d of x+ = A x + B u + w_d (eq. 1) from a box bound.

The paper bounds each axis' disturbance by a box |w| <= w_max; ``disturbance_model`` says how that box
enters the discrete model (see :func:`rvhmpc.models.lti.disturbance_map`): W_d = G Box(w_max). For the
ZOH model G = int_0^dt e^{A s} ds is invertible, so W_d = {w : |G^{-1} w| <= w_max} exactly, even when
some entries of w_max are zero (a lower-dimensional W_d).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.sets import Polytope

__all__ = ["BoxImage"]


@dataclass(frozen=True)
class BoxImage:
    """W = G Box(w_max) = {G d : |d| <= w_max} with G square and invertible.

    Attributes
    ----------
    G : (n, n) ndarray
    w_max : (n,) ndarray
    """

    G: NDArray[np.float64]
    w_max: NDArray[np.float64]

    def __post_init__(self) -> None:
        G = np.array(self.G, float)
        w = np.array(self.w_max, float)
        if G.ndim != 2 or G.shape[0] != G.shape[1] or w.shape != (G.shape[0],):
            raise ValueError(f"G/w_max: need a square G and matching w_max, got {G.shape}, {w.shape}")
        if not (np.all(np.isfinite(G)) and np.all(np.isfinite(w))) or np.any(w < 0):
            raise ValueError("w_max: must be finite and >= 0")
        if abs(np.linalg.det(G)) < 1e-300:
            raise ValueError("G: disturbance map must be invertible")
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "w_max", w)

    @property
    def dim(self) -> int:
        return self.G.shape[0]

    def support(self, d: NDArray[np.float64]) -> NDArray[np.float64] | float:
        """h_W(d) = sum_i |(G' d)_i| w_max_i (exact); d of shape (n,) or (k, n)."""
        d = np.asarray(d, float)
        val = np.abs(d @ self.G) @ self.w_max
        return float(val) if d.ndim == 1 else val

    def vertices(self) -> NDArray[np.float64]:
        """(v, n) vertices G d, d in the corners of the box (duplicates of zero widths removed)."""
        axes = [(-w, w) if w > 0 else (0.0,) for w in self.w_max]
        corners = np.array(list(itertools.product(*axes)), float)
        return corners @ self.G.T

    def polytope(self) -> Polytope:
        """The exact H-representation {w : -w_max <= G^{-1} w <= w_max}."""
        Gi = np.linalg.inv(self.G)
        return Polytope(np.vstack([Gi, -Gi]), np.concatenate([self.w_max, self.w_max]))

    def inflated(self, delta: float) -> BoxImage:
        """G Box(max(w_max, delta)), a full-dimensional superset."""
        return BoxImage(self.G, np.maximum(self.w_max, delta))
