"""The slice of PX4 the loopback stand-in emulates: commander's mode/arming rules and a position loop.

:class:`ModeMachine` (PX4's commander, as far as the bridge relies on it)
    * MAV_CMD_DO_SET_MODE to OFFBOARD is TEMPORARILY_REJECTED unless a setpoint arrived within
      COM_OF_LOSS_T (``offboardCheck``: the offboard signal must be recent) and the stream (no gap
      longer than COM_OF_LOSS_T) has lasted ``standin.offboard_min_stream`` (PX4's docs: the vehicle
      must already receive a setpoint stream before the switch); the first ``standin.offboard_rejects``
      requests are TEMPORARILY_REJECTED regardless (a commander still busy: "try again"); HOLD and
      LAND are always accepted while armed (LAND always, as PX4 allows it as an emergency mode);
      other modes are DENIED (the stand-in has no RC, no mission, no GPS);
    * MAV_CMD_COMPONENT_ARM_DISARM: arming is accepted in OFFBOARD with a recent signal or in HOLD;
      disarming only when landed, or with PX4's force magic 21196;
    * in OFFBOARD, a setpoint stream silent for longer than COM_OF_LOSS_T switches to HOLD (PX4 with
      COM_OBL_RC_ACT = 5 "Hold"; PX4's default 0 "Position" needs an RC, which the stand-in has not);
    * COM_DISARM_LAND: disarm this long after touchdown.
:class:`PositionController` (PX4's multicopter position control, simplified)
    Cascaded P position -> PI velocity loops with PX4's default gains (MPC_XY_P 0.95, MPC_XY_VEL_P_ACC
    1.8, MPC_XY_VEL_I_ACC 0.4, MPC_Z_P 1.0, MPC_Z_VEL_P_ACC 4.0, MPC_Z_VEL_I_ACC 2.0), the tilt limit
    MPC_TILTMAX_AIR 45 deg, and a P attitude loop to body rates (MC_ROLL_P = MC_PITCH_P 6.5, MC_YAW_P
    2.8). Hold holds the position where it began; Land holds x, y and descends at MPC_LAND_SPEED. No
    feed-forward and no jerk-limited trajectory: it stops and holds a vehicle, it is not PX4's
    trajectory generator.
:func:`attitude_rates` (PX4's attitude control of an offboard attitude setpoint)
    The same P gains on the body-frame rotation error to the target attitude.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from rvhmpc.bridge.commands import MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE
from rvhmpc.bridge.px4 import ARM_FORCE_MAGIC, Px4Mode
from rvhmpc.bridge.telemetry import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
from rvhmpc.config import Config, StandInConfig
from rvhmpc.constants import GRAVITY
from rvhmpc.types import Command, VehicleState

__all__ = ["ModeChange", "ModeMachine", "PositionController", "attitude_rates", "px4_params"]

logger = logging.getLogger(__name__)

MAV_RESULT_ACCEPTED, MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED = 0, 1, 2, 3

# PX4 defaults (mc_pos_control, mc_att_control parameter files)
MPC_XY_P, MPC_XY_VEL_P_ACC, MPC_Z_P, MPC_Z_VEL_P_ACC = 0.95, 1.8, 1.0, 4.0
MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC = 0.4, 2.0
MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN = 12.0, 3.0, 1.5
MPC_TILTMAX_AIR = math.radians(45.0)
MC_ATT_P, MC_YAW_P = 6.5, 2.8


@dataclass(frozen=True)
class ModeChange:
    """A mode or arming change of the stand-in, for its result file."""

    t: float
    mode: str
    armed: bool
    why: str


class ModeMachine:
    """Mode, arming and offboard-signal state of the stand-in (module docstring).

    Parameters
    ----------
    settings : StandInConfig
    armed : bool
        Initial arming state (the initial mode is HOLD).
    """

    def __init__(self, settings: StandInConfig, armed: bool) -> None:
        self.settings = settings
        self.mode = Px4Mode.HOLD
        self.armed = bool(armed)
        self.landed = False
        self.last_setpoint_t = -math.inf
        self.stream_start_t = -math.inf
        self.offboard_requests = 0
        self.offboard_entered_t: float | None = None
        self.touchdown_t: float | None = None
        self.history: list[ModeChange] = [ModeChange(0.0, self.mode.name, self.armed, "boot")]

    def _set(self, t: float, mode: Px4Mode | None = None, armed: bool | None = None, why: str = "") -> None:
        self.mode = self.mode if mode is None else mode
        self.armed = self.armed if armed is None else armed
        if self.mode is Px4Mode.OFFBOARD and self.offboard_entered_t is None:
            self.offboard_entered_t = t
        self.history.append(ModeChange(t, self.mode.name, self.armed, why))
        logger.info(
            "stand-in t=%.2f s: %s, %s (%s)", t, self.mode.name, "armed" if self.armed else "disarmed", why
        )

    def setpoint_received(self, t: float) -> None:
        """A valid offboard setpoint arrived at ``t`` [s] (refreshes PX4's offboard signal)."""
        if not self.signal_fresh(t):
            self.stream_start_t = t  # a new stream begins
        self.last_setpoint_t = t

    def signal_fresh(self, t: float) -> bool:
        """PX4's offboard signal: a setpoint within COM_OF_LOSS_T."""
        return t - self.last_setpoint_t <= self.settings.com_of_loss_t

    def command(self, t: float, command: int, params: ArrayLike) -> int:
        """Handle a COMMAND_LONG; returns the MAV_RESULT for its COMMAND_ACK."""
        p = [float(v) for v in params] + [0.0] * 7
        if command == MAV_CMD_DO_SET_MODE:
            return self._set_mode(t, round(p[1]), round(p[2]))
        if command == MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm(t, p[0] > 0.5, round(p[1]) == ARM_FORCE_MAGIC)
        return MAV_RESULT_UNSUPPORTED

    def _set_mode(self, t: float, main: int, sub: int) -> int:
        try:
            mode = Px4Mode((main, sub))
        except ValueError:
            return MAV_RESULT_DENIED
        if mode is self.mode:
            return MAV_RESULT_ACCEPTED
        if mode is Px4Mode.OFFBOARD:
            self.offboard_requests += 1
            streamed = t - self.stream_start_t >= self.settings.offboard_min_stream - 1e-9
            if (
                self.offboard_requests <= self.settings.offboard_rejects
                or not self.signal_fresh(t)
                or not streamed
            ):
                return MAV_RESULT_TEMPORARILY_REJECTED
        elif mode not in (Px4Mode.HOLD, Px4Mode.LAND):
            return MAV_RESULT_DENIED
        self._set(t, mode=mode, why="MAV_CMD_DO_SET_MODE")
        return MAV_RESULT_ACCEPTED

    def _arm(self, t: float, arm: bool, force: bool) -> int:
        if arm == self.armed:
            return MAV_RESULT_ACCEPTED
        if arm:
            ok = (
                force or self.mode is Px4Mode.HOLD or (self.mode is Px4Mode.OFFBOARD and self.signal_fresh(t))
            )
            if not ok:
                return MAV_RESULT_TEMPORARILY_REJECTED
            self._set(t, armed=True, why="MAV_CMD_COMPONENT_ARM_DISARM")
            return MAV_RESULT_ACCEPTED
        if not (self.landed or force):
            return MAV_RESULT_DENIED
        self._set(t, armed=False, why="MAV_CMD_COMPONENT_ARM_DISARM" + (" (forced)" if force else ""))
        return MAV_RESULT_ACCEPTED

    def update(self, t: float) -> str | None:
        """Apply the time-driven rules at ``t`` [s]; returns a STATUSTEXT for what changed, if anything
        (both rules may apply in the same step: the offboard loss and the auto-disarm)."""
        s = self.settings
        texts = []
        if self.mode is Px4Mode.OFFBOARD and not self.signal_fresh(t):
            self._set(
                t, mode=Px4Mode.HOLD, why=f"offboard lost: no setpoint for {t - self.last_setpoint_t:.2f} s"
            )
            texts.append("Failsafe: offboard lost, Hold")
        if (
            self.armed
            and self.landed
            and self.touchdown_t is not None
            and t - self.touchdown_t >= s.auto_disarm_time
        ):
            self._set(t, armed=False, why="landed: auto disarm (COM_DISARM_LAND)")
            texts.append("Disarmed by landing")
        return "; ".join(texts) or None

    def on_touchdown(self, t: float) -> None:
        """The landing gear touched the deck at ``t`` [s]."""
        self.landed = True
        self.touchdown_t = t
        self.history.append(ModeChange(t, self.mode.name, self.armed, "touchdown"))


def px4_params(cfg: Config) -> dict[str, tuple[float, int]]:
    """The PX4 parameters the stand-in answers: name -> (value, MAV_PARAM_TYPE), from its config: what it
    implements (``standin.com_of_loss_t``, Hold on offboard loss, the hover thrust of the simulated
    vehicle's linear thrust curve with ``[plant]``'s scales, ``vehicle.max_body_rates_deg``,
    ``standin.auto_disarm_time``, ``standin.land_speed``)."""
    s, v, p = cfg.standin, cfg.vehicle, cfg.plant
    rates = v.max_body_rates_deg
    hover = p.mass_scale * v.hover_thrust / (p.thrust_scale * v.max_thrust)  # the simulated vehicle's
    return {
        "COM_OF_LOSS_T": (s.com_of_loss_t, MAV_PARAM_TYPE_REAL32),
        "COM_OBL_RC_ACT": (5, MAV_PARAM_TYPE_INT32),
        "MPC_THR_HOVER": (hover, MAV_PARAM_TYPE_REAL32),
        "MC_ROLLRATE_MAX": (rates[0], MAV_PARAM_TYPE_REAL32),
        "MC_PITCHRATE_MAX": (rates[1], MAV_PARAM_TYPE_REAL32),
        "MC_YAWRATE_MAX": (rates[2], MAV_PARAM_TYPE_REAL32),
        "COM_DISARM_LAND": (s.auto_disarm_time, MAV_PARAM_TYPE_REAL32),
        "MPC_LAND_SPEED": (s.land_speed, MAV_PARAM_TYPE_REAL32),
    }


def attitude_rates(state: VehicleState, target: np.ndarray) -> np.ndarray:
    """PX4's attitude loop for an offboard attitude setpoint: FLU body rates [rad/s] that turn the
    vehicle towards the ``target`` attitude (FLU -> ENU matrix), a P law on the body-frame rotation error
    with MC_ROLL_P = MC_PITCH_P = 6.5 and MC_YAW_P = 2.8 (PX4's reduced-attitude split and rate limits
    are not modelled; the caller clips the rates)."""
    err = Rotation.from_matrix(state.rotation.T @ np.asarray(target, float)).as_rotvec()
    return np.array([MC_ATT_P, MC_ATT_P, MC_YAW_P]) * err


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class PositionController:
    """PX4-like position hold (module docstring) with its velocity integrator.

    Parameters
    ----------
    mass, max_thrust : float  [kg], [N]
    max_rates : (3,) array_like  [rad/s]
    """

    def __init__(self, mass: float, max_thrust: float, max_rates: ArrayLike) -> None:
        self.mass, self.max_thrust = float(mass), float(max_thrust)
        self.max_rates = np.asarray(max_rates, float)
        self.reset()

    def reset(self) -> None:
        """Forget the integrator (on every mode change, as PX4 does when the loop is re-enabled)."""
        self._i = np.zeros(3)

    def command(
        self, state: VehicleState, p_sp: ArrayLike, yaw_sp: float, dt: float, v_z_sp: float | None = None
    ) -> Command:
        """Thrust [N] and FLU body rates [rad/s] for one control step of ``dt`` [s].

        Parameters
        ----------
        state : VehicleState
        p_sp : (3,) array_like  [m]
            Position setpoint (world ENU).
        yaw_sp : float  [rad]
        dt : float  [s]
        v_z_sp : float, optional  [m/s]
            Vertical velocity setpoint replacing the z position loop (Land: ``-land_speed``).
        """
        p, v = np.asarray(state.position, float), np.asarray(state.velocity, float)
        e = np.asarray(p_sp, float) - p
        v_sp = np.array([MPC_XY_P * e[0], MPC_XY_P * e[1], MPC_Z_P * e[2] if v_z_sp is None else v_z_sp])
        vxy = float(np.hypot(v_sp[0], v_sp[1]))
        if vxy > MPC_XY_VEL_MAX:
            v_sp[:2] *= MPC_XY_VEL_MAX / vxy
        v_sp[2] = float(np.clip(v_sp[2], -MPC_Z_VEL_MAX_DN, MPC_Z_VEL_MAX_UP))
        ev = v_sp - v
        self._i = np.clip(
            self._i + np.array([MPC_XY_VEL_I_ACC, MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC]) * ev * dt, -3.0, 3.0
        )
        a_sp = np.array([MPC_XY_VEL_P_ACC, MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC]) * ev + self._i
        f = self.mass * (a_sp + np.array([0.0, 0.0, GRAVITY]))
        f[2] = max(f[2], 0.1 * self.mass * GRAVITY)
        fxy = float(np.hypot(f[0], f[1]))
        if fxy > f[2] * math.tan(MPC_TILTMAX_AIR):
            f[:2] *= f[2] * math.tan(MPC_TILTMAX_AIR) / fxy
        b3_sp = f / np.linalg.norm(f)
        R = state.rotation
        axis_body = R.T @ np.cross(R[:, 2], b3_sp)  # rotation that brings b3 onto b3_sp, in the body frame
        rates = np.array(
            [MC_ATT_P * axis_body[0], MC_ATT_P * axis_body[1], MC_YAW_P * _wrap(yaw_sp - state.yaw)]
        )
        thrust = float(np.clip(np.linalg.norm(f), 0.0, self.max_thrust))
        return Command(
            thrust=thrust, body_rates=np.clip(rates, -self.max_rates, self.max_rates), axis_inputs=np.zeros(3)
        )
