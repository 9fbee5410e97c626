"""One-step computation of a polytopic RPI set for prescribed facet normals (Trodden, 2016).

For e+ = Phi e + w, w in W, and fixed normals H (p rows), find offsets h such that
E(h) = {e : H e <= h} satisfies Phi E(h) + W subset of E(h). Trodden's one-step LP:

    maximise   sum_i h_i
    over       h (p,), xi_1..xi_p (each (n,))
    subject to h_i <= H_i Phi xi_i + h_W(H_i)        (1)   i = 1..p
               H xi_i <= h                            (2)   i = 1..p

At the optimum h_i = max_{e in E(h)} H_i Phi e + h_W(H_i) for every i (the RPI fixed point), with the
disturbance term h_W(H_i) evaluated exactly beforehand. The LP is unbounded when no polytope with these
normals is contracted by Phi (e.g. plain coordinate directions for a strongly coupled Phi): we then
raise :class:`UnboundedTubeError` instead of returning a set.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse as sp
from numpy.typing import NDArray

from rvhmpc.errors import RvhmpcError

__all__ = ["OneStepResult", "UnboundedTubeError", "one_step_rpi"]

log = logging.getLogger(__name__)


class UnboundedTubeError(RvhmpcError):
    """The one-step LP is unbounded: the facet normals admit no RPI polytope."""


@dataclass(frozen=True)
class OneStepResult:
    """Offsets of the one-step RPI set.

    Attributes
    ----------
    h : (p,) ndarray
        Offsets at the LP optimum (before any inflation).
    lp_time : float  [s]
        Wall time of the LP solve (HiGHS).
    status : str
    """

    h: NDArray[np.float64]
    lp_time: float
    status: str


def one_step_rpi(Phi: NDArray[np.float64], H: NDArray[np.float64], h_W: NDArray[np.float64]) -> OneStepResult:
    """Solve Trodden's one-step LP with HiGHS.

    Parameters
    ----------
    Phi : (n, n) ndarray
        Schur-stable closed-loop matrix A + BK.
    H : (p, n) ndarray
        Facet normals (rows).
    h_W : (p,) ndarray
        Support of W in each normal, h_W(H_i).

    Raises
    ------
    UnboundedTubeError
        When the LP is unbounded for these normals.
    RuntimeError
        On any other solver failure.
    """
    p, n = H.shape
    # Variable vector: [h (p), xi_1 (n), ..., xi_p (n)].
    nv = p + p * n
    c = np.zeros(nv)
    c[:p] = -1.0  # maximise sum h
    HPhi = H @ Phi
    # (1): h_i - H_i Phi xi_i <= h_W_i
    rows1 = sp.lil_matrix((p, nv))
    for i in range(p):
        rows1[i, i] = 1.0
        rows1[i, p + i * n : p + (i + 1) * n] = -HPhi[i]
    # (2): H xi_i - h <= 0, for every i (p blocks of p rows)
    blocks = []
    for i in range(p):
        blk = sp.lil_matrix((p, nv))
        blk[:, :p] = -np.eye(p)
        blk[:, p + i * n : p + (i + 1) * n] = H
        blocks.append(blk)
    A_ub = sp.vstack([rows1.tocsr(), *[b.tocsr() for b in blocks]]).tocsr()
    b_ub = np.concatenate([h_W, np.zeros(p * p)])
    t0 = time.perf_counter()
    res = scipy.optimize.linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=(None, None), method="highs")
    lp_time = time.perf_counter() - t0
    if res.status == 3:
        raise UnboundedTubeError(
            "one-step RPI LP is unbounded: no polytope with these facet normals is invariant; "
            "use ellipsoid-shaped normals (the default) or more rotations per plane"
        )
    if res.status != 0:
        raise RuntimeError(f"one-step RPI LP failed: {res.message}")
    h = np.asarray(res.x[:p], float)
    log.debug("one-step LP: %d facets, %.1f ms", p, 1e3 * lp_time)
    return OneStepResult(h=h, lp_time=lp_time, status=res.message)
