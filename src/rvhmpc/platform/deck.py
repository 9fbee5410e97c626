"""True (ground-truth) deck motion models implementing :class:`~rvhmpc.platform.state.DeckMotion`.

Each degree of freedom (DOF) of the deck is an independent sum of sinusoids around a nominal pose. The
DOFs are ordered ``(x, y, z, roll, pitch, yaw)`` throughout this module, with translations in [m] and
angles in [rad] (Euler convention of :mod:`rvhmpc.platform.state`):

.. math::  q_i(t) = q_{i,0} + \\sum_k a_{ik} \\sin(\\omega_{ik} t + \\varphi_{ik}),

so velocities and Euler rates are analytic:
:math:`\\dot q_i(t) = \\sum_k a_{ik} \\omega_{ik} \\cos(\\omega_{ik} t + \\varphi_{ik})`.

Models
------
* :class:`PeriodicDeck` -- one sinusoid per DOF; :func:`table_iii_deck` (the Gazebo robustness study,
  Table III of the paper), :func:`stewart_pitch_deck` (the hardware experiment, Section V-D: a
  harmonic pitch of 15 deg amplitude and 7 s period) and :func:`static_deck` (a fixed tilted deck).
* :class:`MultiSineDeck` -- several sinusoids per DOF; :func:`sea_state_deck` draws them from a
  Bretschneider (two-parameter Pierson-Moskowitz) wave spectrum.

Helpers: :func:`sample_states` (a sequence of true states on a time grid, e.g. the ideal prediction
over a horizon) and :func:`motion_bounds` (sampled maxima of speed, attitude and attitude rate).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.constants import GRAVITY
from rvhmpc.platform.state import DeckMotion, DeckState

__all__ = [
    "DOF_NAMES",
    "MotionBounds",
    "MultiSineDeck",
    "PeriodicDeck",
    "bretschneider_spectrum",
    "motion_bounds",
    "sample_states",
    "sea_state_deck",
    "static_deck",
    "stewart_pitch_deck",
    "table_iii_deck",
]

logger = logging.getLogger(__name__)

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
"""Order of the six deck degrees of freedom used by every per-DOF array in this package."""

N_DOF = 6


# Frequency band (in multiples of the spectral peak frequency) from which sea-state components are drawn.
# The Bretschneider spectrum holds ~95 % of its variance in [0.6, 2.5] * w_p; the truncated variance is
# rescaled to the full Hs^2 / 16.
SEA_STATE_BAND = (0.6, 2.5)


def _as_vector(name: str, value: ArrayLike, size: int, *, nonnegative: bool = False) -> NDArray[np.float64]:
    """Validate and freeze a per-DOF vector; errors name the field."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: all entries must be finite, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0.0):
        raise ValueError(f"{name}: all entries must be >= 0, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _as_component_matrix(name: str, value: ArrayLike, *, nonnegative: bool = False) -> NDArray[np.float64]:
    """Validate and freeze a (6, K) per-DOF component matrix; errors name the field."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != N_DOF:
        raise ValueError(f"{name}: expected shape (6, K), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: all entries must be finite")
    if nonnegative and np.any(arr < 0.0):
        raise ValueError(f"{name}: all entries must be >= 0")
    arr.setflags(write=False)
    return arr


def _sum_of_sines(
    t: float,
    offset: NDArray[np.float64],
    amplitude: NDArray[np.float64],
    frequency: NDArray[np.float64],
    phase: NDArray[np.float64],
) -> DeckState:
    """Evaluate q(t) and qdot(t) for (6, K) component matrices around a (6,) offset."""
    arg = frequency * t + phase
    q = offset + np.sum(amplitude * np.sin(arg), axis=1)
    qd = np.sum(amplitude * frequency * np.cos(arg), axis=1)
    return DeckState(
        t=float(t),
        position=q[:3].copy(),
        velocity=qd[:3].copy(),
        euler=q[3:].copy(),
        euler_rate=qd[3:].copy(),
    )


@dataclass(frozen=True, eq=False)
class MotionBounds:
    """Maxima of the deck motion, per axis (e.g. for a reachability or initial-feasibility check).

    Attributes
    ----------
    max_excursion : (3,) ndarray  [m]
        max |p_i(t) - offset_i|.
    max_speed : (3,) ndarray  [m/s]
        max |v_i(t)|.
    max_abs_euler : (3,) ndarray  [rad]
        max |eta_i(t)| (roll, pitch, yaw), including the nominal attitude.
    max_abs_euler_rate : (3,) ndarray  [rad/s]
        max |d eta_i / dt|.
    """

    max_excursion: NDArray[np.float64]
    max_speed: NDArray[np.float64]
    max_abs_euler: NDArray[np.float64]
    max_abs_euler_rate: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MultiSineDeck:
    """Deck whose every DOF is a sum of K sinusoids (a "sea state").

    Parameters
    ----------
    amplitude : (6, K) array_like  [m, m, m, rad, rad, rad]
        a_ik >= 0, rows ordered as :data:`DOF_NAMES`. Unused components may have zero amplitude.
    frequency : (6, K) array_like  [rad/s]
        Angular frequencies w_ik >= 0.
    phase : (6, K) array_like  [rad]
        Phases phi_ik.
    offset : (3,) array_like  [m]
        Nominal deck-centre position (default: origin, z = 0).
    attitude_offset : (3,) array_like  [rad]
        Nominal (roll, pitch, yaw) (default: level, zero yaw).

    Notes
    -----
    The arrays are copied and made read-only. Equality is identity (``eq=False``) because the fields are
    arrays.
    """

    amplitude: NDArray[np.float64]
    frequency: NDArray[np.float64]
    phase: NDArray[np.float64]
    offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    attitude_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        amp = _as_component_matrix("amplitude", self.amplitude, nonnegative=True)
        freq = _as_component_matrix("frequency", self.frequency, nonnegative=True)
        phase = _as_component_matrix("phase", self.phase)
        if freq.shape != amp.shape:
            raise ValueError(f"frequency: shape {freq.shape} differs from amplitude shape {amp.shape}")
        if phase.shape != amp.shape:
            raise ValueError(f"phase: shape {phase.shape} differs from amplitude shape {amp.shape}")
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "frequency", freq)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "offset", _as_vector("offset", self.offset, 3))
        object.__setattr__(self, "attitude_offset", _as_vector("attitude_offset", self.attitude_offset, 3))

    @property
    def n_components(self) -> int:
        """Number of sinusoids K per DOF."""
        return int(self.amplitude.shape[1])

    @property
    def nominal(self) -> NDArray[np.float64]:
        """(6,) nominal pose [m, m, m, rad, rad, rad] around which the deck oscillates."""
        return np.concatenate([self.offset, self.attitude_offset])

    def state(self, t: float) -> DeckState:
        """True deck state at time ``t``.

        Parameters
        ----------
        t : float  [s]

        Returns
        -------
        DeckState
        """
        return _sum_of_sines(float(t), self.nominal, self.amplitude, self.frequency, self.phase)

    def bounds(self) -> MotionBounds:
        """Analytic upper bounds (triangle inequality: sum of a_ik and of a_ik w_ik over k).

        Returns
        -------
        MotionBounds
            Tight for a single component per DOF; conservative for several.
        """
        exc = np.sum(self.amplitude, axis=1)
        rate = np.sum(self.amplitude * self.frequency, axis=1)
        return MotionBounds(
            max_excursion=exc[:3],
            max_speed=rate[:3],
            max_abs_euler=np.abs(self.attitude_offset) + exc[3:],
            max_abs_euler_rate=rate[3:],
        )

    def scaled(self, factor: float) -> MultiSineDeck:
        """Copy with every amplitude multiplied by ``factor`` >= 0 (frequencies, phases, offsets kept)."""
        if not (np.isfinite(factor) and factor >= 0.0):
            raise ValueError(f"factor: must be finite and >= 0, got {factor!r}")
        return replace(self, amplitude=factor * self.amplitude)


@dataclass(frozen=True, eq=False)
class PeriodicDeck:
    """Deck with one sinusoid per DOF: q_i(t) = offset_i + a_i sin(w_i t + phase_i).

    Parameters
    ----------
    amplitude : (6,) array_like  [m, m, m, rad, rad, rad]
        a_i >= 0 for (x, y, z, roll, pitch, yaw).
    frequency : (6,) array_like  [rad/s]
        Angular frequencies w_i >= 0.
    phase : (6,) array_like  [rad]
        Phases (default zero; the paper does not state them).
    offset : (3,) array_like  [m]
        Nominal deck-centre position (default: origin, z = 0).
    attitude_offset : (3,) array_like  [rad]
        Nominal (roll, pitch, yaw) (default zero). A static tilted deck is ``amplitude = 0`` with a
        non-zero ``attitude_offset``.

    Raises
    ------
    ValueError
        Non-finite entries, wrong shapes, negative amplitudes or frequencies; the message names the field.
    """

    amplitude: NDArray[np.float64]
    frequency: NDArray[np.float64]
    phase: NDArray[np.float64] = field(default_factory=lambda: np.zeros(N_DOF))
    offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    attitude_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        amplitude = _as_vector("amplitude", self.amplitude, N_DOF, nonnegative=True)
        frequency = _as_vector("frequency", self.frequency, N_DOF, nonnegative=True)
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "frequency", frequency)
        object.__setattr__(self, "phase", _as_vector("phase", self.phase, N_DOF))
        object.__setattr__(self, "offset", _as_vector("offset", self.offset, 3))
        object.__setattr__(self, "attitude_offset", _as_vector("attitude_offset", self.attitude_offset, 3))

    @property
    def nominal(self) -> NDArray[np.float64]:
        """(6,) nominal pose [m, m, m, rad, rad, rad]."""
        return np.concatenate([self.offset, self.attitude_offset])

    @property
    def period(self) -> NDArray[np.float64]:
        """(6,) period 2 pi / w_i [s] per DOF (inf for w_i = 0)."""
        moving = self.frequency > 0.0
        safe = np.where(moving, self.frequency, 1.0)
        return np.where(moving, 2.0 * np.pi / safe, np.inf)

    def state(self, t: float) -> DeckState:
        """True deck state at time ``t``.

        Parameters
        ----------
        t : float  [s]

        Returns
        -------
        DeckState
        """
        return _sum_of_sines(
            float(t), self.nominal, self.amplitude[:, None], self.frequency[:, None], self.phase[:, None]
        )

    def bounds(self) -> MotionBounds:
        """Exact maxima: excursion a_i, speed / rate a_i w_i, attitude |offset| + a_i.

        Returns
        -------
        MotionBounds
        """
        rate = self.amplitude * self.frequency
        return MotionBounds(
            max_excursion=self.amplitude[:3].copy(),
            max_speed=rate[:3],
            max_abs_euler=np.abs(self.attitude_offset) + self.amplitude[3:],
            max_abs_euler_rate=rate[3:],
        )

    def scaled(self, factor: float) -> PeriodicDeck:
        """Copy with every amplitude multiplied by ``factor`` >= 0 (frequencies, phases, offsets kept)."""
        if not (np.isfinite(factor) and factor >= 0.0):
            raise ValueError(f"factor: must be finite and >= 0, got {factor!r}")
        return replace(self, amplitude=factor * self.amplitude)

    def as_multisine(self) -> MultiSineDeck:
        """The same motion as a one-component :class:`MultiSineDeck`."""
        return MultiSineDeck(
            amplitude=self.amplitude[:, None],
            frequency=self.frequency[:, None],
            phase=self.phase[:, None],
            offset=self.offset,
            attitude_offset=self.attitude_offset,
        )


def static_deck(euler: ArrayLike = (0.0, 0.0, 0.0), offset: ArrayLike | None = None) -> PeriodicDeck:
    """A deck at rest with a fixed attitude (e.g. the 15 deg roll / 30 deg pitch case of Section V-A).

    Parameters
    ----------
    euler : (3,) array_like  [rad]
        (roll, pitch, yaw).
    offset : (3,) array_like  [m], optional
        Deck-centre position (default origin).

    Returns
    -------
    PeriodicDeck
        Zero amplitudes.
    """
    return PeriodicDeck(
        amplitude=np.zeros(N_DOF),
        frequency=np.zeros(N_DOF),
        offset=np.zeros(3) if offset is None else offset,
        attitude_offset=euler,
    )


def table_iii_deck(
    phase: ArrayLike | None = None,
    offset: ArrayLike | None = None,
) -> PeriodicDeck:
    """Platform motion of the Gazebo robustness study (Table III of the paper).

    Amplitudes (x, y, z) = (0.2, 0.3, 0.3) m at (0.3, 0.5, 0.8) rad/s; (roll, pitch, yaw) =
    (10, 20, 5) deg at (0.4, 0.2, 0.1) rad/s.

    Parameters
    ----------
    phase : (6,) array_like  [rad], optional
        Phases (the paper does not state them; default zero).
    offset : (3,) array_like  [m], optional
        Nominal deck-centre position (default origin).

    Returns
    -------
    PeriodicDeck
    """
    amplitude = np.array([0.2, 0.3, 0.3, np.deg2rad(10.0), np.deg2rad(20.0), np.deg2rad(5.0)])
    frequency = np.array([0.3, 0.5, 0.8, 0.4, 0.2, 0.1])
    return PeriodicDeck(
        amplitude=amplitude,
        frequency=frequency,
        phase=np.zeros(N_DOF) if phase is None else phase,
        offset=np.zeros(3) if offset is None else offset,
    )


def stewart_pitch_deck(
    pitch_deg: float,
    period: float,
    phase: float = 0.0,
    offset: ArrayLike | None = None,
) -> PeriodicDeck:
    """Hardware-experiment platform (Section V-D): a harmonic pitch (the paper's: 15 deg, 7 s period).

    Parameters
    ----------
    pitch_deg : float  [deg]
        Pitch amplitude (``deck.stewart_pitch_deg``).
    period : float  [s]
        Pitch period (``deck.stewart_period``).
    phase : float  [rad]
        Pitch phase (default 0).
    offset : (3,) array_like  [m], optional
        Nominal deck-centre position (default origin).

    Returns
    -------
    PeriodicDeck
        All other DOFs at rest.
    """
    amplitude = np.zeros(N_DOF)
    frequency = np.zeros(N_DOF)
    phases = np.zeros(N_DOF)
    amplitude[4] = np.deg2rad(pitch_deg)
    frequency[4] = 2.0 * np.pi / period
    phases[4] = phase
    return PeriodicDeck(
        amplitude=amplitude,
        frequency=frequency,
        phase=phases,
        offset=np.zeros(3) if offset is None else offset,
    )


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
        Non-positive or non-finite H_s or T_p, K < 1, negative gains (the message names the argument).
    """
    for name, val in (("significant_height", significant_height), ("peak_period", peak_period)):
        if not (np.isfinite(val) and val > 0.0):
            raise ValueError(f"{name}: must be finite and > 0, got {val!r}")
    if int(n_components) != n_components or n_components < 1:
        raise ValueError(f"n_components: must be an integer >= 1, got {n_components!r}")
    if not np.isfinite(heading):
        raise ValueError(f"heading: must be finite, got {heading!r}")
    for name, val in (
        ("heave_gain", heave_gain),
        ("slope_gain", slope_gain),
        ("surge_gain", surge_gain),
        ("yaw_gain", yaw_gain),
    ):
        if not (np.isfinite(val) and val >= 0.0):
            raise ValueError(f"{name}: must be finite and >= 0, got {val!r}")
    n = int(n_components)
    rng = np.random.default_rng(seed)
    wp = 2.0 * np.pi / peak_period
    edges = np.linspace(SEA_STATE_BAND[0] * wp, SEA_STATE_BAND[1] * wp, n + 1)
    dw = np.diff(edges)
    w = edges[:-1] + rng.uniform(0.0, 1.0, n) * dw
    eps = rng.uniform(0.0, 2.0 * np.pi, n)
    a = np.sqrt(2.0 * bretschneider_spectrum(w, significant_height, peak_period) * dw)
    a *= (significant_height / 4.0) / np.sqrt(np.sum(a**2) / 2.0)
    k = w**2 / GRAVITY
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
    phases = np.mod(phases, 2.0 * np.pi)
    logger.debug(
        "sea state Hs=%.3g m Tp=%.3g s: %d components, seed=%r", significant_height, peak_period, n, seed
    )
    return MultiSineDeck(
        amplitude=np.abs(coeffs),
        frequency=np.tile(w, (N_DOF, 1)),
        phase=phases,
        offset=np.zeros(3) if offset is None else offset,
    )


def sample_states(deck: DeckMotion, t0: float, dt: float, n_steps: int) -> list[DeckState]:
    """True deck states on the grid t0, t0 + dt, ..., t0 + n_steps dt (the "ideal prediction").

    Parameters
    ----------
    deck : DeckMotion
    t0 : float  [s]
    dt : float  [s]
        > 0.
    n_steps : int
        >= 0.

    Returns
    -------
    list of DeckState
        Length ``n_steps + 1``.
    """
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt: must be finite and > 0, got {dt!r}")
    if int(n_steps) != n_steps or n_steps < 0:
        raise ValueError(f"n_steps: must be an integer >= 0, got {n_steps!r}")
    return [deck.state(t0 + j * dt) for j in range(int(n_steps) + 1)]


def motion_bounds(deck: DeckMotion, horizon: float, t0: float = 0.0, dt: float = 0.01) -> MotionBounds:
    """Maxima of |velocity|, |attitude| and |attitude rate| of any deck, sampled over a time window.

    Parameters
    ----------
    deck : DeckMotion
    horizon : float  [s]
        Window length (> 0); use a few of the slowest periods for a periodic deck.
    t0 : float  [s]
        Window start.
    dt : float  [s]
        Sampling step (> 0).

    Returns
    -------
    MotionBounds
        ``max_excursion`` is half the sampled peak-to-peak range of each position coordinate.

    Notes
    -----
    Sampled maxima are lower bounds on the true suprema; :meth:`PeriodicDeck.bounds` and
    :meth:`MultiSineDeck.bounds` give analytic upper bounds.
    """
    if not (np.isfinite(horizon) and horizon > 0.0):
        raise ValueError(f"horizon: must be finite and > 0, got {horizon!r}")
    n = int(np.ceil(horizon / dt))
    states = sample_states(deck, t0, dt, n)
    pos = np.array([s.position for s in states])
    vel = np.array([s.velocity for s in states])
    eul = np.array([s.euler for s in states])
    rate = np.array([s.euler_rate for s in states])
    return MotionBounds(
        max_excursion=0.5 * (pos.max(axis=0) - pos.min(axis=0)),
        max_speed=np.abs(vel).max(axis=0),
        max_abs_euler=np.abs(eul).max(axis=0),
        max_abs_euler_rate=np.abs(rate).max(axis=0),
    )
