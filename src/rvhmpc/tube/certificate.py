"""Certificate of robust positive invariance: Phi E + W subset of E, checked facet by facet by LP.

For E = {e : H e <= h}: E is RPI iff for every facet i,
    max_{e in E} H_i Phi e + h_W(H_i) <= h_i,
i.e. h_E(Phi' H_i') + h_W(H_i) <= h_i. The margin of facet i is the slack h_i - (that maximum); the
certificate holds when every margin is >= -tol (tol absolute, rows of H of unit norm).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.sets import Polytope

__all__ = ["RPICertificate", "certify_rpi"]


@dataclass(frozen=True)
class RPICertificate:
    """Outcome of :func:`certify_rpi`.

    Attributes
    ----------
    margins : (p,) ndarray
        h_i - max_{e in E} H_i Phi e - h_W(H_i), per facet.
    tol : float
    """

    margins: NDArray[np.float64]
    tol: float

    @property
    def ok(self) -> bool:
        return bool(np.all(self.margins >= -self.tol))

    @property
    def min_margin(self) -> float:
        return float(np.min(self.margins))


def certify_rpi(
    E: Polytope,
    Phi: NDArray[np.float64],
    support_W: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    tol: float,
) -> RPICertificate:
    """Check Phi E + W subset of E by one LP per facet (HiGHS via :meth:`Polytope.support`).

    Parameters
    ----------
    E : Polytope
    Phi : (n, n) ndarray
    support_W : callable
        h_W for rows of a (p, n) array.
    tol : float
        Absolute tolerance; the facet normals of E are normalised before the check.
    """
    H = np.asarray(E.A, float)
    h = np.asarray(E.b, float)
    scale = np.linalg.norm(H, axis=1)
    Hn, hn = H / scale[:, None], h / scale
    reach = np.atleast_1d(E.support(Hn @ Phi)) + np.atleast_1d(support_W(Hn))
    return RPICertificate(margins=hn - reach, tol=tol)
