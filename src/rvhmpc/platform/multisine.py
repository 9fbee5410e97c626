"""Sum-of-sines deck motion: the per-DOF model shared by every true deck of :mod:`rvhmpc.platform.deck`.

Each degree of freedom (DOF) of the deck, ordered as :data:`DOF_NAMES` ``(x, y, z, roll, pitch, yaw)``
with translations in [m] and angles in [rad], is a sum of K sinusoids around a nominal pose,

.. math::  q_i(t) = q_{i,0} + \\sum_k a_{ik} \\sin(\\omega_{ik} t + \\varphi_{ik}),
           \\qquad \\dot q_i(t) = \\sum_k a_{ik} \\omega_{ik} \\cos(\\omega_{ik} t + \\varphi_{ik}).

This module holds :class:`MultiSineDeck` (K components per DOF, e.g. a sea state from
:func:`rvhmpc.platform.sea_state.sea_state_deck`), :class:`MotionBounds` and the validation and
evaluation helpers that :class:`~rvhmpc.platform.deck.PeriodicDeck` (one component per DOF) shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.platform.state import DeckState

__all__ = ["DOF_NAMES", "N_DOF", "MotionBounds", "MultiSineDeck"]

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
"""Order of the six deck degrees of freedom used by every per-DOF array in this package."""

N_DOF = 6
"""Number of deck degrees of freedom."""


def as_vector(name: str, value: ArrayLike, size: int, *, nonnegative: bool = False) -> NDArray[np.float64]:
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


def as_component_matrix(name: str, value: ArrayLike, *, nonnegative: bool = False) -> NDArray[np.float64]:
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


def sum_of_sines(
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
        amp = as_component_matrix("amplitude", self.amplitude, nonnegative=True)
        freq = as_component_matrix("frequency", self.frequency, nonnegative=True)
        phase = as_component_matrix("phase", self.phase)
        if freq.shape != amp.shape:
            raise ValueError(f"frequency: shape {freq.shape} differs from amplitude shape {amp.shape}")
        if phase.shape != amp.shape:
            raise ValueError(f"phase: shape {phase.shape} differs from amplitude shape {amp.shape}")
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "frequency", freq)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "offset", as_vector("offset", self.offset, 3))
        object.__setattr__(self, "attitude_offset", as_vector("attitude_offset", self.attitude_offset, 3))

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
        return sum_of_sines(float(t), self.nominal, self.amplitude, self.frequency, self.phase)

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
