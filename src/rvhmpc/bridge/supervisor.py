"""The safety supervisor: limits checked every step and before every send, independent of the MPC.

It knows nothing of the controller's internals: it sees the age of the inputs, the vehicle state, the
feasibility of the last landing step and the setpoint about to be sent. Its rules (``[supervisor]``):

========================  ==========================================================================
reason                    fires when
========================  ==========================================================================
``link-lost``             no HEARTBEAT from the vehicle for ``link_timeout``
``state-stale``           the latest vehicle state is older than ``state_max_age`` (or none yet)
``deck-stale``            the latest deck pose is older than ``deck_max_age`` (or none yet)
``non-finite``            a NaN or inf arrived in the vehicle state, the deck pose or the command
``geofence``              the vehicle's position leaves the box [``geofence_min``, ``geofence_max``]
``tilt``                  the thrust axis is more than ``max_tilt_deg`` from vertical
``body-rate``             a measured body rate exceeds ``max_body_rate``
``infeasible``            more than ``max_infeasible_steps`` consecutive landing steps had no plan (no
                          feasible horizon, an invalid input or a solver error: the pilot's own test
                          for a go-around); approach steps are planned and do not count
``bad-setpoint``          a setpoint is non-finite or outside its bounds (it is then never sent)
``deck-implausible``      a deck pose whose normal points down or tilts beyond
                          ``bridge.deck_max_tilt_deg``, or whose height is outside
                          ``bridge.deck_height_range`` (:func:`deck_pose_problem`: a stream in another
                          frame or quaternion order)
========================  ==========================================================================

Any violation means abort: the bridge stops the offboard stream and commands ``abort_mode``.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rvhmpc.bridge.setpoint import RateSetpoint
from rvhmpc.config import Config, SupervisorConfig
from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = ["AbortReason", "Supervisor", "Verdict", "Violation", "check_setpoint", "deck_pose_problem"]

logger = logging.getLogger(__name__)

#: Relative slack on the setpoint bounds (float32 rounding on the wire is ~6e-8).
SETPOINT_BOUND_TOL = 1e-6
#: Ages within this of their limit [s] are not beyond it (clock arithmetic rounding: 26.65 - 26.45 > 0.2).
AGE_TOL = 1e-9


class AbortReason(str, enum.Enum):
    """Why the supervisor aborts (the values are the names in the flight log)."""

    LINK_LOST = "link-lost"
    STATE_STALE = "state-stale"
    DECK_STALE = "deck-stale"
    NON_FINITE = "non-finite"
    GEOFENCE = "geofence"
    TILT = "tilt"
    BODY_RATE = "body-rate"
    INFEASIBLE = "infeasible"
    BAD_SETPOINT = "bad-setpoint"
    DECK_IMPLAUSIBLE = "deck-implausible"
    # Raised by the bridge's flight sequence, not by a supervisor rule:
    REFUSED = "refused"
    """The vehicle refused OFFBOARD or arming (COMMAND_ACK not ACCEPTED, or none)."""
    LANDING_TIMEOUT = "landing-timeout"
    """No touchdown within ``mission.t_max`` of the engage (the pilot committed)."""
    NEVER_FEASIBLE = "never-feasible"
    """The pilot never committed within ``mission.t_max`` of the engage: no horizon became feasible."""
    MODE_CHANGED = "mode-changed"
    """The vehicle left OFFBOARD or disarmed by itself (an operator or a PX4 failsafe took over)."""


@dataclass(frozen=True)
class Violation:
    """One broken rule: the reason and a sentence with the measured value and the limit."""

    reason: AbortReason
    message: str

    def as_dict(self) -> dict:
        return {"reason": self.reason.value, "message": self.message}


@dataclass(frozen=True)
class Verdict:
    """Result of one check: ``ok`` when no rule is broken; ``violations`` in the table's order."""

    violations: tuple[Violation, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def primary(self) -> Violation | None:
        """The first violation (the logged reason of an abort), or None."""
        return self.violations[0] if self.violations else None


def _age_violation(
    reason: AbortReason, what: str, t: float, stamp: float | None, limit: float
) -> Violation | None:
    if stamp is None:
        return Violation(reason, f"no {what} received yet")
    age = t - stamp
    if age > limit + AGE_TOL:
        return Violation(reason, f"{what} is {age:.3f} s old (limit {limit:.3f} s)")
    return None


def check_setpoint(sp: RateSetpoint, rate_limits: ArrayLike) -> Violation | None:
    """Pre-send check of a setpoint: finite *as float32* (the wire type) and within its bounds.

    Parameters
    ----------
    sp : RateSetpoint
    rate_limits : (3,) array_like  [rad/s]
        Bounds of |roll|, |pitch|, |yaw| rate.

    Returns
    -------
    Violation or None
        ``bad-setpoint`` naming the offending field, or None when the setpoint may be sent.
    """
    values = np.array([sp.thrust, *np.asarray(sp.rates_frd, float).reshape(3)], dtype=float)
    with np.errstate(over="ignore"):
        wire = values.astype(np.float32)
    names = ("thrust", "roll rate", "pitch rate", "yaw rate")
    for name, v, w in zip(names, values, wire):
        if not (math.isfinite(v) and np.isfinite(w)):
            return Violation(AbortReason.BAD_SETPOINT, f"setpoint {name} is {v!r} (not finite as float32)")
    if sp.q_wxyz is not None:
        q = np.asarray(sp.q_wxyz, float)
        if (
            q.shape != (4,)
            or not np.all(np.isfinite(q.astype(np.float32)))
            or abs(np.linalg.norm(q) - 1) > 1e-3
        ):
            return Violation(
                AbortReason.BAD_SETPOINT, f"setpoint attitude {q.tolist()} is not a unit quaternion"
            )
    if not (-SETPOINT_BOUND_TOL <= values[0] <= 1.0 + SETPOINT_BOUND_TOL):
        return Violation(AbortReason.BAD_SETPOINT, f"setpoint thrust {values[0]:.4f} outside [0, 1]")
    limits = np.asarray(rate_limits, float).reshape(3)
    for name, v, lim in zip(names[1:], values[1:], limits):
        if abs(v) > lim * (1.0 + SETPOINT_BOUND_TOL):
            return Violation(
                AbortReason.BAD_SETPOINT, f"setpoint {name} {v:.3f} rad/s beyond +-{lim:.3f} rad/s"
            )
    return None


def deck_pose_problem(
    m: DeckMeasurement, max_tilt_deg: float, height_range: tuple[float, float]
) -> str | None:
    """Why a finite deck pose is implausible, or None (``bridge.deck_max_tilt_deg``, ``deck_height_range``).

    Parameters
    ----------
    m : DeckMeasurement
        Project frames: ENU world, FLU deck body, Euler (phi, theta, psi) [rad].
    max_tilt_deg : float  [deg]
    height_range : (float, float)  [m]

    Returns
    -------
    str or None
        A sentence with the measured value, the limit and the likely cause.
    """
    phi, theta = float(m.euler[0]), float(m.euler[1])
    normal_z = math.cos(phi) * math.cos(theta)  # z of the deck normal R e3 (R = Rz Ry Rx)
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, normal_z))))
    hint = "is the stream in another frame (NED?) or quaternion order (w first?)"
    if normal_z <= 0.0:
        return f"deck pose implausible: its normal points down (tilt {tilt:.1f} deg); {hint}"
    if tilt > max_tilt_deg:
        return (
            f"deck pose implausible: tilt {tilt:.1f} deg beyond bridge.deck_max_tilt_deg = "
            f"{max_tilt_deg:g} deg; {hint}"
        )
    z, (lo, hi) = float(m.position[2]), height_range
    if not lo <= z <= hi:
        return (
            f"deck pose implausible: height {z:.2f} m outside bridge.deck_height_range [{lo:g}, {hi:g}] m; "
            f"{hint} (or the origin not at the deck)"
        )
    return None


class Supervisor:
    """Stateful checker of the rules of the module docstring.

    Parameters
    ----------
    settings : SupervisorConfig
    """

    def __init__(self, settings: SupervisorConfig) -> None:
        self.settings = settings
        self._lo = np.asarray(settings.geofence_min, float)
        self._hi = np.asarray(settings.geofence_max, float)
        self.infeasible_streak = 0

    @classmethod
    def from_config(cls, cfg: Config, camera: bool = False) -> Supervisor:
        """The supervisor of ``cfg.supervisor``; ``camera``: the deck is measured by an onboard camera
        (``camera_deck_max_age`` is the deck-age limit)."""
        s = cfg.supervisor
        return cls(dataclasses.replace(s, deck_max_age=s.camera_deck_max_age) if camera else s)

    def record_step(self, infeasible_landing_step: bool) -> None:
        """Count consecutive landing steps with no feasible horizon; any other step (a feasible one, an
        approach after a go-around) ends the run of them."""
        self.infeasible_streak = self.infeasible_streak + 1 if infeasible_landing_step else 0

    def check(
        self,
        t: float,
        state: VehicleState | None,
        state_time: float | None,
        deck_time: float | None,
        heartbeat_time: float | None,
        non_finite: tuple[str, ...] = (),
        require_deck: bool = True,
    ) -> Verdict:
        """Check the inputs of a step at time ``t`` [s] (all times on the bridge's clock).

        Parameters
        ----------
        t : float  [s]
        state : VehicleState or None
            Latest vehicle state (project frames).
        state_time, deck_time, heartbeat_time : float or None  [s]
            When the latest vehicle state, deck pose and HEARTBEAT were received (None: never).
        non_finite : tuple of str
            Descriptions of the non-finite inputs seen since the last check (e.g. ``"deck pose"``).
        require_deck : bool
            Apply the deck-age rule (False while no deck pose is needed, e.g. after touchdown).
        """
        s = self.settings
        v: list[Violation | None] = [
            _age_violation(AbortReason.LINK_LOST, "vehicle HEARTBEAT", t, heartbeat_time, s.link_timeout),
            _age_violation(AbortReason.STATE_STALE, "vehicle state", t, state_time, s.state_max_age),
            _age_violation(AbortReason.DECK_STALE, "deck pose", t, deck_time, s.deck_max_age)
            if require_deck
            else None,
        ]
        if non_finite:
            v.append(Violation(AbortReason.NON_FINITE, "non-finite input: " + "; ".join(non_finite)))
        if state is not None:
            v.extend(self._state_rules(state))
        if self.infeasible_streak > s.max_infeasible_steps:
            v.append(
                Violation(
                    AbortReason.INFEASIBLE,
                    f"{self.infeasible_streak} consecutive landing steps with no feasible horizon "
                    f"(limit {s.max_infeasible_steps})",
                )
            )
        return Verdict(tuple(x for x in v if x is not None))

    def _state_rules(self, state: VehicleState) -> list[Violation]:
        s = self.settings
        out = []
        p = np.asarray(state.position, float)
        if np.any(p < self._lo) or np.any(p > self._hi):
            out.append(
                Violation(
                    AbortReason.GEOFENCE,
                    f"position {np.round(p, 3).tolist()} m outside the geofence "
                    f"{self._lo.tolist()} .. {self._hi.tolist()}",
                )
            )
        b3z = float(np.clip(state.thrust_axis[2], -1.0, 1.0))
        tilt = math.degrees(math.acos(b3z))
        if tilt > s.max_tilt_deg:
            out.append(Violation(AbortReason.TILT, f"tilt {tilt:.1f} deg beyond {s.max_tilt_deg:.1f} deg"))
        rate = float(np.max(np.abs(state.body_rates)))
        if rate > s.max_body_rate:
            out.append(
                Violation(
                    AbortReason.BODY_RATE, f"body rate {rate:.2f} rad/s beyond {s.max_body_rate:.2f} rad/s"
                )
            )
        return out
