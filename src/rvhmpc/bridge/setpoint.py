"""The offboard setpoint: collective thrust [N] and FLU body rates -> PX4's normalised thrust and FRD rates.

PX4 takes SET_ATTITUDE_TARGET with the attitude ignored (type_mask bit 7) as a body-rate setpoint in
FRD and a normalised collective thrust in [0, 1] (``thrust_body[2] = -thrust`` for a multicopter). The
map from newtons is PX4's hover-thrust model: ``u = u_hover T / (m g)``, exact for a thrust curve linear
through hover (PX4's THR_MDL_FAC linearises the motor curve; its hover-thrust estimator provides
u_hover). The result is saturated to what PX4 accepts anyway: u in [0, 1] and each rate within the
vehicle's rate limits.

``bridge.setpoint = "attitude"`` (:func:`attitude_setpoint`) sends instead the attitude the command
reaches: the measured attitude turned by the (saturated) body rates over ``bridge.attitude_lead`` per
axis, as an FRD -> NED quaternion, with the body rates ignored (PX4 uses the attitude and the thrust of
such a SET_ATTITUDE_TARGET and does not take rate feed-forward with it). With PX4's P attitude loop of
gain K the vehicle then turns by the planned rotation within the period dt when the lead is
``dt / (1 - exp(-K dt))``; if the stream stops, PX4 holds that attitude (a few degrees from the plan),
not the rotation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rvhmpc.bridge.frames import attitude_to_mavlink, body_from_frd, body_to_frd
from rvhmpc.types import Command, VehicleState

__all__ = [
    "RateSetpoint",
    "attitude_setpoint",
    "rate_setpoint",
    "thrust_from_normalised",
    "thrust_to_normalised",
]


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
    q_wxyz : (4,) ndarray or None
        Attitude target (FRD -> NED, scalar-first) of an attitude setpoint; None: a rate setpoint. An
        attitude setpoint keeps the rates it was made from in ``rates_frd`` (checked, not sent).
    """

    thrust: float
    rates_frd: NDArray[np.float64]
    saturated: bool = False
    q_wxyz: NDArray[np.float64] | None = None

    @property
    def rates_flu(self) -> NDArray[np.float64]:
        """(3,) ndarray  [rad/s] -- the same rates in the project's FLU body frame."""
        return body_from_frd(self.rates_frd)

    def as_dict(self) -> dict:
        """JSON-ready view (for the flight log)."""
        out = {
            "thrust": float(self.thrust),
            "rates_frd": [float(v) for v in self.rates_frd],
            "saturated": bool(self.saturated),
        }
        if self.q_wxyz is not None:
            out["q_wxyz"] = [float(v) for v in self.q_wxyz]
        return out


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


def attitude_setpoint(rate_sp: RateSetpoint, state: VehicleState, lead: ArrayLike) -> RateSetpoint:
    """The attitude setpoint of a rate setpoint (module docstring).

    Parameters
    ----------
    rate_sp : RateSetpoint
        From :func:`rate_setpoint` (saturated rates, normalised thrust).
    state : VehicleState
        The measured state the command was computed from.
    lead : (3,) array_like  [s]
        ``bridge.attitude_lead``: how long each body rate (roll, pitch, yaw) is integrated.

    Returns
    -------
    RateSetpoint
        The same thrust and rates, with ``q_wxyz`` the target attitude. Non-finite rates give a
        non-finite quaternion (the supervisor's to reject).
    """
    turn = rate_sp.rates_flu * np.asarray(lead, dtype=float).reshape(3)
    if not np.all(np.isfinite(turn)):
        q = np.full(4, math.nan)
    else:
        target = Rotation.from_quat(state.quaternion) * Rotation.from_rotvec(turn)  # body-frame turn
        q = attitude_to_mavlink(target.as_quat())
    return RateSetpoint(rate_sp.thrust, rate_sp.rates_frd, rate_sp.saturated, q)
