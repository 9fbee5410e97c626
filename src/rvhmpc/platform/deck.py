"""True (ground-truth) deck motion models implementing :class:`~rvhmpc.platform.state.DeckMotion`.

Each degree of freedom (DOF) of the deck is an independent sum of sinusoids around a nominal pose. The
DOFs are ordered ``(x, y, z, roll, pitch, yaw)`` throughout this package, with translations in [m] and
angles in [rad] (Euler convention of :mod:`rvhmpc.platform.state`):

.. math::  q_i(t) = q_{i,0} + \\sum_k a_{ik} \\sin(\\omega_{ik} t + \\varphi_{ik}),

so velocities and Euler rates are analytic:
:math:`\\dot q_i(t) = \\sum_k a_{ik} \\omega_{ik} \\cos(\\omega_{ik} t + \\varphi_{ik})`.

Models
------
* :class:`PeriodicDeck` -- one sinusoid per DOF; :func:`table_iii_deck` (the Gazebo robustness study,
  Table III of the paper), :func:`stewart_pitch_deck` (the hardware experiment, Section V-D: a
  harmonic pitch of 15 deg amplitude and 7 s period) and :func:`static_deck` (a fixed tilted deck).
* :class:`MultiSineDeck` -- several sinusoids per DOF (:mod:`rvhmpc.platform.multisine`);
  :func:`sea_state_deck` draws them from a Bretschneider (two-parameter Pierson-Moskowitz) wave spectrum
  (:mod:`rvhmpc.platform.sea_state`). Both are re-exported here.

Helpers: :func:`sample_states` (a sequence of true states on a time grid, e.g. the ideal prediction
over a horizon) and :func:`motion_bounds` (sampled maxima of speed, attitude and attitude rate).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.platform.multisine import (
    DOF_NAMES,
    N_DOF,
    MotionBounds,
    MultiSineDeck,
    as_vector,
    sum_of_sines,
)
from rvhmpc.platform.sea_state import SEA_STATE_BAND, bretschneider_spectrum, sea_state_deck
from rvhmpc.platform.state import DeckMotion, DeckState

__all__ = [
    "DOF_NAMES",
    "SEA_STATE_BAND",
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
        amplitude = as_vector("amplitude", self.amplitude, N_DOF, nonnegative=True)
        frequency = as_vector("frequency", self.frequency, N_DOF, nonnegative=True)
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "frequency", frequency)
        object.__setattr__(self, "phase", as_vector("phase", self.phase, N_DOF))
        object.__setattr__(self, "offset", as_vector("offset", self.offset, 3))
        object.__setattr__(self, "attitude_offset", as_vector("attitude_offset", self.attitude_offset, 3))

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
        return sum_of_sines(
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
