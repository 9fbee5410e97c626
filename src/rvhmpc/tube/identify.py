"""W from data: the residuals of eq. (11) along logged runs and a box bound that covers them.

For consecutive control steps k, k+1 of one axis (states x_k as the controller used them, after every
feed-forward: known drag, the disturbance estimate; the axis input u_k held over the period) the discrete
residual of the model x+ = A x + B u + w is

    w_k = x_{k+1} - A x_k - B u_k                                                         (eq. 1)

With the ZOH disturbance model (``tube.disturbance_model = "zoh"``) a disturbance *rate* d held over the
period enters as w = G d, G = int_0^dt e^{A s} ds (invertible for the axes of eq. 11), so each residual
maps back to the rate d_k = G^{-1} w_k, in the units of ``axes.*.w_max``. :func:`propose_w_max` takes, per
component, the ``coverage`` quantile of |d_k|: the box Box(w_max) then holds that fraction of the
residuals component-wise; :func:`box_coverage` gives the fraction of residual vectors inside a box
(all components at once), which is smaller: a box of 99 % quantiles of 3 components holds about 97 % of
independent residual vectors. :func:`propose_w_vectors` proposes the box that holds the stated share of
the residual *vectors*: the per-component quantile box q, scaled by the ``coverage`` quantile s of the
whitened residuals' largest component, r_k = max_i |d_k,i| / q_i; Box(s q) then holds at least that
share of the vectors exactly (s >= 1 whenever several components miss at different steps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "WProposal",
    "axis_residuals",
    "box_coverage",
    "box_inside",
    "component_coverage",
    "propose_w_max",
    "propose_w_vectors",
    "residual_rates",
]


def axis_residuals(
    X: NDArray[np.float64], U: NDArray[np.float64], A: NDArray[np.float64], B: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Discrete residuals w_k = x_{k+1} - A x_k - B u_k of consecutive steps.

    Parameters
    ----------
    X : (K, n) ndarray
        Axis states at consecutive control steps.
    U : (K, m) ndarray
        Inputs held from step k to k + 1.
    A, B : (n, n), (n, m) ndarray
        Discrete model of the axis.

    Returns
    -------
    (K - 1, n) ndarray
    """
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float).reshape(len(X), -1)
    if len(X) < 2:
        return np.zeros((0, X.shape[1] if X.ndim == 2 else 0))
    return X[1:] - X[:-1] @ np.asarray(A).T - U[:-1] @ np.asarray(B).T


def residual_rates(W: NDArray[np.float64], G: NDArray[np.float64]) -> NDArray[np.float64]:
    """Disturbance rates d_k = G^{-1} w_k of discrete residuals (rows of ``W``)."""
    return np.linalg.solve(np.asarray(G, float), np.asarray(W, float).T).T


def propose_w_max(rates: NDArray[np.float64], coverage: float) -> NDArray[np.float64]:
    """Per component, the ``coverage`` quantile of |d| (0 without data)."""
    if not 0.0 < coverage <= 1.0:
        raise ValueError(f"coverage: must be in (0, 1], got {coverage}")
    rates = np.asarray(rates, dtype=float)
    if len(rates) == 0:
        return np.zeros(rates.shape[1] if rates.ndim == 2 else 0)
    return np.quantile(np.abs(rates), coverage, axis=0)


#: A per-component quantile at or below this is a component without disturbance (the linear plant's
#: positions: rounding only); it is bounded by its largest value and left out of the whitening.
ZERO_COMPONENT = 1e-12


def propose_w_vectors(rates: NDArray[np.float64], coverage: float) -> NDArray[np.float64]:
    """The box Box(s q) holding at least ``coverage`` of the residual vectors (module docstring).

    Parameters
    ----------
    rates : (K, n) ndarray
        Residual disturbance rates d_k.
    coverage : float
        Share of the vectors to hold, in (0, 1].

    Returns
    -------
    (n,) ndarray
        w_max (0 without data).
    """
    if not 0.0 < coverage <= 1.0:
        raise ValueError(f"coverage: must be in (0, 1], got {coverage}")
    rates = np.abs(np.asarray(rates, dtype=float))
    if len(rates) == 0:
        return np.zeros(rates.shape[1] if rates.ndim == 2 else 0)
    q = np.quantile(rates, coverage, axis=0, method="inverted_cdf")
    live = q > ZERO_COMPONENT
    w = np.where(live, q, np.max(rates, axis=0))
    if not live.any():
        return w
    r = np.max(rates[:, live] / q[live], axis=1)
    s = float(np.quantile(r, coverage, method="inverted_cdf"))
    w[live] = s * q[live]
    return w


def box_inside(
    rates: NDArray[np.float64], w_max: NDArray[np.float64], rel_tol: float = 1e-9
) -> NDArray[np.bool_]:
    """(K,) mask of the residual rates d_k with |d_k| <= w_max in every component."""
    rates = np.asarray(rates, dtype=float).reshape(len(rates), -1)
    w = np.asarray(w_max, dtype=float)
    return np.all(np.abs(rates) <= w * (1 + rel_tol) + 1e-12, axis=1)


def box_coverage(rates: NDArray[np.float64], w_max: NDArray[np.float64], rel_tol: float = 1e-9) -> float:
    """Fraction of residual rates d_k with |d_k| <= w_max in every component (NaN without data)."""
    if len(rates) == 0:
        return float("nan")
    return float(np.mean(box_inside(rates, w_max, rel_tol)))


def component_coverage(
    rates: NDArray[np.float64], w_max: NDArray[np.float64], rel_tol: float = 1e-9
) -> NDArray[np.float64]:
    """Per component, the fraction of residual rates with |d_k,i| <= w_max,i (NaN without data).

    A W with a zero component (the paper's: no disturbance on positions) holds no residual vector of a
    real plant, whose integration leaves ~1e-3 on every component; this says which components it misses.
    """
    rates = np.asarray(rates, dtype=float)
    w = np.asarray(w_max, dtype=float)
    if len(rates) == 0:
        return np.full(w.shape, np.nan)
    return np.mean(np.abs(rates) <= w * (1 + rel_tol) + 1e-12, axis=0)


@dataclass(frozen=True)
class WProposal:
    """A proposed W for one axis and how the data sit in it and in the W in use.

    Attributes
    ----------
    axis : str
    samples : int
        Residuals used.
    coverage : float
        The share of residual vectors the proposal holds (:func:`propose_w_vectors`).
    w_max : (n,) ndarray
        Proposed ``axes.<axis>.w_max`` (rates, ZOH model).
    inside_proposed : float
        Fraction of residual vectors inside Box(w_max) (all components).
    inside_current : float
        Fraction inside the W in use.
    inside_current_each : (n,) ndarray or None
        Per component, the fraction inside the W in use (:func:`component_coverage`).
    """

    axis: str
    samples: int
    coverage: float
    w_max: NDArray[np.float64]
    inside_proposed: float
    inside_current: float
    inside_current_each: NDArray[np.float64] | None = None
    w_component: NDArray[np.float64] | None = None
    """The per-component ``coverage`` quantiles (:func:`propose_w_max`), for comparison."""
    inside_component: float | None = None
    """Fraction of residual vectors inside Box(w_component)."""
    w_current: NDArray[np.float64] | None = None
    """The w_max in use the ``inside_current`` figures are of (None: the config's)."""
