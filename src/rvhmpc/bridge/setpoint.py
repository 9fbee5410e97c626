"""The offboard setpoint: collective thrust [N] and FLU body rates -> PX4's normalised thrust and FRD rates.

PX4 takes SET_ATTITUDE_TARGET with the attitude ignored (type_mask bit 7) as a body-rate setpoint in
FRD and a normalised collective thrust in [0, 1] (``thrust_body[2] = -thrust`` for a multicopter). The
map from newtons is PX4's hover-thrust model: ``u = u_hover T / (m g)``, exact for a thrust curve linear
through hover (PX4's THR_MDL_FAC linearises the motor curve; its hover-thrust estimator provides
u_hover). The result is saturated to what PX4 accepts anyway: u in [0, 1] and each rate within the
vehicle's rate limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.bridge.frames import body_from_frd, body_to_frd
from rvhmpc.types import Command

__all__ = ["RateSetpoint", "rate_setpoint", "thrust_from_normalised", "thrust_to_normalised"]


@dataclass(frozen=True, eq=False)
class RateSetpoint:
    """What goes on the wire in one SET_ATTITUDE_TARGET.

    Attributes
    ----------
    thrust : float  [-]
        Normalised collective thrust, nominally in [0, 1].
    rates_frd : (3,) ndarray  [rad/s]
        Body rates (roll, pitch, yaw) in FRD.
    saturated : bool
        The command was clipped (thrust or a rate) to produce it.
    """

    thrust: float
    rates_frd: NDArray[np.float64]
    saturated: bool = False

    @property
    def rates_flu(self) -> NDArray[np.float64]:
        """(3,) ndarray  [rad/s] -- the same rates in the project's FLU body frame."""
        return body_from_frd(self.rates_frd)

    def as_dict(self) -> dict:
        """JSON-ready view (for the flight log)."""
        return {
            "thrust": float(self.thrust),
            "rates_frd": [float(v) for v in self.rates_frd],
            "saturated": bool(self.saturated),
        }


def thrust_to_normalised(thrust: float, mass: float, hover_thrust: float, gravity: float) -> float:
    """Collective thrust [N] -> PX4 normalised thrust ``hover_thrust * T / (m g)`` (not clipped)."""
    return hover_thrust * float(thrust) / (mass * gravity)


def thrust_from_normalised(u: float, mass: float, hover_thrust: float, gravity: float) -> float:
    """Inverse of :func:`thrust_to_normalised`: ``u m g / hover_thrust`` [N]."""
    return float(u) * mass * gravity / hover_thrust


def rate_setpoint(
    cmd: Command,
    mass: float,
    hover_thrust: float,
    rate_limits: ArrayLike,
    gravity: float,
) -> RateSetpoint:
    """The setpoint PX4 receives for ``cmd`` (see the module docstring).

    Parameters
    ----------
    cmd : Command
        Thrust [N] along body +z and FLU body rates [rad/s].
    mass : float  [kg]
    hover_thrust : float  [-]
        Normalised thrust at hover, in (0, 1).
    rate_limits : (3,) array_like  [rad/s]
        Saturation of |roll|, |pitch|, |yaw| rate.
    gravity : float  [m/s^2]

    Returns
    -------
    RateSetpoint
        Non-finite inputs stay non-finite (they are the supervisor's to reject, never silently fixed).
    """
    u = thrust_to_normalised(cmd.thrust, mass, hover_thrust, gravity)
    limits = np.asarray(rate_limits, dtype=float).reshape(3)
    rates = body_to_frd(cmd.body_rates)
    u_sat = min(max(u, 0.0), 1.0) if math.isfinite(u) else u
    rates_sat = np.clip(rates, -limits, limits)
    saturated = bool(u_sat != u or np.any(rates_sat != rates))
    return RateSetpoint(thrust=float(u_sat), rates_frd=rates_sat, saturated=saturated)
