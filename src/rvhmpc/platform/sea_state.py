"""A deck riding an irregular long-crested sea: Bretschneider spectrum and :func:`sea_state_deck`.

:func:`bretschneider_spectrum` is the two-parameter Pierson-Moskowitz wave spectrum; :func:`sea_state_deck`
draws a :class:`~rvhmpc.platform.multisine.MultiSineDeck` from it in four steps (its docstring), one
helper per step: :func:`_component_frequencies` (1), :func:`_wave_amplitudes` (2), :func:`_wave_phases`
(3) and :func:`_raft_response` (4).
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.constants import GRAVITY
from rvhmpc.platform.multisine import N_DOF, MultiSineDeck

__all__ = ["SEA_STATE_BAND", "bretschneider_spectrum", "sea_state_deck"]

logger = logging.getLogger(__name__)

# Frequency band (in multiples of the spectral peak frequency) from which sea-state components are drawn.
# The Bretschneider spectrum holds ~95 % of its variance in [0.6, 2.5] * w_p; the truncated variance is
# rescaled to the full Hs^2 / 16.
SEA_STATE_BAND = (0.6, 2.5)


def bretschneider_spectrum(
    omega: ArrayLike, significant_height: float, peak_period: float
) -> NDArray[np.float64]:
    """Two-parameter Pierson-Moskowitz (Bretschneider / ITTC) wave spectrum.

    .. math:: S(w) = \\frac{5}{16} H_s^2 \\frac{w_p^4}{w^5} \\exp\\left(-\\frac{5}{4}(w_p/w)^4\\right),
              \\quad w_p = 2\\pi/T_p,

    whose zeroth moment is exactly H_s^2 / 16.

    Parameters
    ----------
    omega : (M,) array_like  [rad/s]
        Positive angular frequencies.
    significant_height : float  [m]
    peak_period : float  [s]

    Returns
    -------
    (M,) ndarray  [m^2 s / rad]
    """
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * np.pi / peak_period
    return 5.0 / 16.0 * significant_height**2 * wp**4 / w**5 * np.exp(-1.25 * (wp / w) ** 4)


def sea_state_deck(
    significant_height: float,
    peak_period: float,
    n_components: int = 12,
    seed: int | None = 0,
    *,
    heading: float = np.pi / 4.0,
    heave_gain: float = 1.0,
    slope_gain: float = 1.0,
    surge_gain: float = 0.3,
    yaw_gain: float = 0.3,
    offset: ArrayLike | None = None,
) -> MultiSineDeck:
    """A deck riding an irregular long-crested sea, drawn from a Bretschneider spectrum.

    Algorithm
    ---------
    1. Split the band [0.6, 2.5] w_p (w_p = 2 pi / T_p) into ``n_components`` equal bins and draw one
       frequency uniformly inside each bin (the jitter avoids an exactly periodic record).
    2. Wave amplitudes a_k = sqrt(2 S(w_k) dw), rescaled so that sum a_k^2 / 2 = H_s^2 / 16, i.e. the
       heave record has exactly the requested significant height (before ``heave_gain``).
    3. Random wave phases eps_k ~ U[0, 2 pi) from ``numpy.random.default_rng(seed)``.
    4. Map each wave component eta_k = a_k cos(w_k t + eps_k), travelling at ``heading`` beta relative
       to the deck x axis, to deck motion with a crude "wave-following raft" response:

       * heave z: ``heave_gain`` * eta (RAO 1: a small vessel following the surface);
       * pitch / roll: ``slope_gain`` * the local wave slope, slope amplitude k_k a_k with the deep-water
         dispersion k = w^2 / g, projected as theta = -d eta / dx (cos beta) and phi = +d eta / dy
         (sin beta), so the deck normal follows the surface normal for unit gain;
       * surge / sway x, y: ``surge_gain`` * the horizontal orbital displacement a_k (along beta);
       * yaw: ``yaw_gain`` * k_k a_k (a nominal coupling; real yaw is set by the vessel and its heading).

    Real vessels filter short waves and amplify near their roll/pitch resonances; no hull RAO is
    modelled, so the gains are the knobs for matching a particular vessel.

    Parameters
    ----------
    significant_height : float  [m]
        H_s > 0 (4 x standard deviation of the surface elevation).
    peak_period : float  [s]
        T_p > 0, the period of the spectral peak.
    n_components : int
        K >= 1, sinusoids per DOF.
    seed : int or None
        Seed for ``numpy.random.default_rng``; the same seed gives the same deck.
    heading : float  [rad]
        Wave propagation direction relative to the deck x axis (0 = head/following seas: pitch only).
    heave_gain, slope_gain, surge_gain, yaw_gain : float  [-]
        Non-negative response gains (see step 4).
    offset : (3,) array_like  [m], optional
        Nominal deck-centre position.

    Returns
    -------
    MultiSineDeck
        ``amplitude``, ``frequency``, ``phase`` of shape (6, K).

    Raises
    ------
    ValueError
        Non-positive or non-finite H_s or T_p, K < 1, a non-finite heading, negative gains (the message
        names the argument).
    """
    gains = dict(heave_gain=heave_gain, slope_gain=slope_gain, surge_gain=surge_gain, yaw_gain=yaw_gain)
    _check_sea_state(significant_height, peak_period, n_components, heading, gains)
    n = int(n_components)
    rng = np.random.default_rng(seed)
    w, dw = _component_frequencies(rng, 2.0 * np.pi / peak_period, n)
    a = _wave_amplitudes(w, dw, significant_height, peak_period)
    eps = _wave_phases(rng, n)
    amplitude, phase = _raft_response(a, w, eps, heading, **gains)
    logger.debug(
        "sea state Hs=%.3g m Tp=%.3g s: %d components, seed=%r", significant_height, peak_period, n, seed
    )
    offset = np.zeros(3) if offset is None else offset
    return MultiSineDeck(amplitude=amplitude, frequency=np.tile(w, (N_DOF, 1)), phase=phase, offset=offset)


def _check_sea_state(
    significant_height: float, peak_period: float, n_components: int, heading: float, gains: dict[str, float]
) -> None:
    """Refuse non-positive or non-finite H_s, T_p, K < 1, a non-finite heading or negative gains."""
    for name, val in (("significant_height", significant_height), ("peak_period", peak_period)):
        if not (np.isfinite(val) and val > 0.0):
            raise ValueError(f"{name}: must be finite and > 0, got {val!r}")
    if int(n_components) != n_components or n_components < 1:
        raise ValueError(f"n_components: must be an integer >= 1, got {n_components!r}")
    if not np.isfinite(heading):
        raise ValueError(f"heading: must be finite, got {heading!r}")
    for name, val in gains.items():
        if not (np.isfinite(val) and val >= 0.0):
            raise ValueError(f"{name}: must be finite and >= 0, got {val!r}")


def _component_frequencies(
    rng: np.random.Generator, peak_frequency: float, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Step 1: one frequency drawn uniformly in each of ``n`` equal bins of :data:`SEA_STATE_BAND` w_p.

    Returns
    -------
    w : (n,) ndarray  [rad/s]
        The component frequencies.
    dw : (n,) ndarray  [rad/s]
        The bin widths.
    """
    edges = np.linspace(SEA_STATE_BAND[0] * peak_frequency, SEA_STATE_BAND[1] * peak_frequency, n + 1)
    dw = np.diff(edges)
    w = edges[:-1] + rng.uniform(0.0, 1.0, n) * dw
    return w, dw


def _wave_amplitudes(
    w: NDArray[np.float64], dw: NDArray[np.float64], significant_height: float, peak_period: float
) -> NDArray[np.float64]:
    """Step 2: (n,) amplitudes a_k = sqrt(2 S(w_k) dw_k) [m], rescaled so that sum a_k^2 / 2 = H_s^2 / 16."""
    a = np.sqrt(2.0 * bretschneider_spectrum(w, significant_height, peak_period) * dw)
    a *= (significant_height / 4.0) / np.sqrt(np.sum(a**2) / 2.0)
    return a


def _wave_phases(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """Step 3: (n,) random wave phases eps_k ~ U[0, 2 pi) [rad]."""
    return rng.uniform(0.0, 2.0 * np.pi, n)


def _raft_response(
    a: NDArray[np.float64],
    w: NDArray[np.float64],
    eps: NDArray[np.float64],
    heading: float,
    *,
    heave_gain: float,
    slope_gain: float,
    surge_gain: float,
    yaw_gain: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Step 4: the wave components eta_k = a_k cos(w_k t + eps_k) mapped to the six DOFs of the deck.

    Returns
    -------
    amplitude : (6, n) ndarray  [m, m, m, rad, rad, rad]
        Non-negative amplitudes of the form amplitude * sin(w t + phase); a negative coefficient is
        absorbed in the phase (+ pi).
    phase : (6, n) ndarray  [rad]
        Phases in [0, 2 pi).
    """
    k = w**2 / GRAVITY  # deep-water dispersion
    slope = k * a
    # Signed coefficients c and phases of each DOF, in the form c * sin(w t + phase).
    # eta = a cos(wt + eps) = a sin(wt + eps + pi/2); horizontal orbital displacement = a sin(wt + eps);
    # d eta/dx = a k cos(beta) sin(wt + eps), d eta/dy = a k sin(beta) sin(wt + eps).
    cb, sb = np.cos(heading), np.sin(heading)
    coeffs = np.stack(
        [
            surge_gain * a * cb,
            surge_gain * a * sb,
            heave_gain * a,
            slope_gain * slope * sb,
            -slope_gain * slope * cb,
            yaw_gain * slope,
        ]
    )
    phases = np.stack([eps, eps, eps + np.pi / 2.0, eps, eps, eps])
    phases = phases + np.where(coeffs < 0.0, np.pi, 0.0)
    return np.abs(coeffs), np.mod(phases, 2.0 * np.pi)
