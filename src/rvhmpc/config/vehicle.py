"""The vehicle (one physical description for the simulated plant and the controller's model) and the
controller's own settings.

``[vehicle]`` holds the Holybro X500 of PX4's public Gazebo model (the paper's vehicle, Sec. V-D): mass,
inertia, arm length, rotor thrust and moment coefficients, maximum rotor speed, motor time constant.
Values that model does not give (drag, landing-gear feet, the body-rate gain of the simulated inner loop)
are our choices, documented at each field. Every component is built from these fields: the RotorPy plant
(:func:`rvhmpc.plants.vehicle.rotorpy_params`), the touchdown detector (the feet), the landing reference
(the gear height) and the controller (mass, thrust limit). ``[control]`` holds what only the controller
uses: the yaw loop, the feed-forward terms and the disturbance estimator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.constants import GRAVITY
from rvhmpc.errors import ConfigError

__all__ = ["TILT_MODELS", "TILT_REFERENCES", "ControlConfig", "MissionConfig", "VehicleConfig"]

TILT_MODELS = ("hover", "flat")
TILT_REFERENCES = ("attitude", "acceleration")
DESCENTS = ("normal", "none")


def _positive(name: str, *values: float, allow_zero: bool = False) -> None:
    for v in values:
        if not (math.isfinite(v) and (v >= 0 if allow_zero else v > 0)):
            raise ConfigError(f"{name}: must be finite and {'>= 0' if allow_zero else '> 0'}, got {v!r}")


@dataclass(frozen=True)
class VehicleConfig:
    """A quadrotor in X configuration (default: the Holybro X500 of PX4's Gazebo model)."""

    mass: float
    """Take-off mass [kg] (PX4 X500 model)."""
    inertia: tuple[float, float, float]
    """Principal moments of inertia (Ixx, Iyy, Izz) [kg m^2]; products of inertia are zero."""
    arm_length: float
    """Centre of mass to each rotor hub, in the body x-y plane [m]."""
    k_eta: float
    """Rotor thrust coefficient, thrust = k_eta omega^2 [N/(rad/s)^2] (PX4 ``motorConstant``)."""
    moment_constant: float
    """Rotor drag torque over thrust [m] (PX4 ``momentConstant``): k_m = moment_constant k_eta."""
    rotor_speed_min: float
    """[rad/s]"""
    rotor_speed_max: float
    """[rad/s] (PX4 ``maxRotVelocity``); the thrust limit is 4 k_eta omega_max^2 = 34.19 N."""
    tau_m: float
    """First-order motor time constant [s] (PX4 ``timeConstantUp``)."""
    drag_coefficients: tuple[float, float, float]
    """Quadratic parasitic drag along body x, y, z [N/(m/s)^2] (ours: 0.5 rho C_d A with C_d ~ 1 and
    frontal/top areas of about 0.05/0.10 m^2)."""
    k_d: float
    """Rotor drag (H-force) coefficient [N/(rad/s m/s)] (ours: a linear drag rate of ~0.3 1/s at hover)."""
    k_z: float
    """Induced-inflow coefficient [N/(rad/s m/s)] (ours, equal to k_d)."""
    k_h: float
    """Translational-lift coefficient [N/(m/s)^2] (not identified for the X500: 0)."""
    k_flap: float
    """Blade-flapping moment coefficient [N m/(rad/s m/s)] (not identified: 0)."""
    motor_noise_std: float
    """Standard deviation of white noise on the rotor speeds per physics step [rad/s]."""
    rate_gains: tuple[float, float, float]
    """Body-rate loop gains (roll, pitch, yaw) of the simulated inner loop [1/s] (ours: with the 12.5 ms
    motor lag, 40 1/s gives damping ~0.7 and a 63 % rise of a pitch-rate step in ~30 ms; yaw 20 1/s, since
    its authority is small)."""
    max_body_rates_deg: tuple[float, float, float]
    """Limits |p|, |q|, |r| of body-rate commands [deg/s] (PX4 MC_ROLLRATE_MAX, MC_PITCHRATE_MAX,
    MC_YAWRATE_MAX)."""
    gear_height: float
    """Centre of mass to the plane of the landing-gear feet [m] (ours: the X500's skids)."""
    gear_half_width: float
    """The four feet sit at (+-w, +-w, -gear_height) in the body frame [m] (ours: the ends of the skids)."""
    aero: bool
    """Simulate the aerodynamic forces (drag terms above); wind acts only through them."""

    def __post_init__(self) -> None:
        _positive("mass", self.mass)
        _positive("inertia", *self.inertia)
        _positive("arm_length", self.arm_length)
        _positive("k_eta", self.k_eta)
        _positive("rotor_speed_max", self.rotor_speed_max)
        _positive("tau_m", self.tau_m)
        _positive("rate_gains", *self.rate_gains)
        _positive("max_body_rates_deg", *self.max_body_rates_deg)
        for name in ("moment_constant", "rotor_speed_min", "k_d", "k_z", "k_h", "k_flap", "motor_noise_std"):
            _positive(name, getattr(self, name), allow_zero=True)
        _positive("drag_coefficients", *self.drag_coefficients, allow_zero=True)
        if self.rotor_speed_min >= self.rotor_speed_max:
            raise ConfigError(
                f"rotor_speed_min: must be below rotor_speed_max ({self.rotor_speed_max}), "
                f"got {self.rotor_speed_min}"
            )
        if not (0 <= self.gear_height < 2):
            raise ConfigError(f"gear_height: must be in [0, 2) m, got {self.gear_height}")
        if not (0 < self.gear_half_width < 2):
            raise ConfigError(f"gear_half_width: must be in (0, 2) m, got {self.gear_half_width}")
        if self.hover_thrust >= self.max_thrust:
            raise ConfigError(
                f"mass: hover thrust m g = {self.hover_thrust:.2f} N reaches the thrust limit "
                f"4 k_eta omega_max^2 = {self.max_thrust:.2f} N; lower the mass or raise k_eta or "
                "rotor_speed_max"
            )

    # ------------------------------------------------------------------ derived quantities (written once)
    @property
    def k_m(self) -> float:
        """Rotor drag-torque coefficient k_m = moment_constant k_eta [N m/(rad/s)^2]."""
        return self.moment_constant * self.k_eta

    @property
    def max_thrust(self) -> float:
        """Collective thrust limit 4 k_eta omega_max^2 [N] (34.19 N for the X500)."""
        return 4.0 * self.k_eta * self.rotor_speed_max**2

    @property
    def hover_thrust(self) -> float:
        """m g [N]."""
        return self.mass * GRAVITY

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at which four rotors give the hover thrust [rad/s]."""
        return math.sqrt(self.hover_thrust / (4.0 * self.k_eta))

    @property
    def thrust_to_weight(self) -> float:
        """max_thrust / hover_thrust [-]."""
        return self.max_thrust / self.hover_thrust

    @property
    def inertia_matrix(self) -> NDArray[np.float64]:
        """(3, 3) body-frame inertia [kg m^2]."""
        return np.diag(np.asarray(self.inertia, dtype=float))

    @property
    def max_body_rates(self) -> NDArray[np.float64]:
        """(3,) limits of |p|, |q|, |r| [rad/s]."""
        return np.radians(np.asarray(self.max_body_rates_deg, dtype=float))

    @property
    def foot_points(self) -> NDArray[np.float64]:
        """(4, 3) landing-gear contact points in the body frame (FLU) relative to the centre of mass [m]."""
        w, h = self.gear_half_width, self.gear_height
        return np.array([[w, w, -h], [w, -w, -h], [-w, -w, -h], [-w, w, -h]])

    @property
    def rotor_positions(self) -> NDArray[np.float64]:
        """(4, 3) rotor hubs r1..r4 (front-left, front-right, rear-right, rear-left) in the body frame [m]."""
        d = self.arm_length * math.sqrt(0.5)
        return np.array([[d, d, 0.0], [d, -d, 0.0], [-d, -d, 0.0], [-d, d, 0.0]])

    @property
    def rotor_directions(self) -> NDArray[np.float64]:
        """(4,) sign of each rotor's drag torque about body +z (+1 CW, -1 CCW seen from above; PX4 quad-X)."""
        return np.array([1.0, -1.0, 1.0, -1.0])


@dataclass(frozen=True)
class ControlConfig:
    """The controller's settings beyond Table I (see :mod:`rvhmpc.control`): yaw loop, feed-forward terms,
    the disturbance estimator and the position hold used before the landing is enabled."""

    yaw_kp: float
    """Yaw PD proportional gain [1/s] (the paper controls yaw separately with a PD loop)."""
    yaw_kd: float
    """Yaw PD derivative gain [-] on the yaw-rate error."""
    max_yaw_rate: float
    """Bound on the commanded yaw rate [rad/s]."""
    rate_time_constant: float
    """Time constant of the vehicle's body-rate loop assumed by the rate command's lead [s] (0 = none;
    0.03 s is the measured 63 % rise of the simulated X500's loop)."""
    drag_rate: float
    """Known linear horizontal drag rate c [1/s] (a_drag = -c v), compensated by feed-forward (0 = none);
    the X500's rotor drag is 4 k_d omega_hover / m ~ 0.3 1/s."""
    drag_rate_z: float
    """Known linear vertical drag rate [1/s], compensated by feed-forward (0 = none)."""
    tilt_model: str
    """Sense of the tilt states of eq. (11): "hover" (the paper's: b3_x / b3_z, the a_z tan(tilt) term left
    to W) or "flat" (horizontal acceleration over g, exact, but demands large rotations at low thrust)."""
    tilt_reference: str
    """Tilt states of the reference: "attitude" (those of a thrust axis along the deck normal, the drag
    and the estimated acceleration included, :func:`rvhmpc.control.attitude_tilt_reference`) or
    "acceleration" (v0.1: the deck tilt alone, so a steady wind d tilts the touchdown by ~ d / g)."""
    disturbance_observer_tau: float
    """Time constant of the unknown-acceleration (wind) estimator [s]; 0 = off."""
    disturbance_max: float
    """Bound on each component of the disturbance estimate [m/s^2]."""
    estimate_while_landing: bool
    """Keep estimating during the landing (True), or freeze the estimate made while holding (v0.1)."""
    disturbance_rate_max: float
    """Bound on the change rate of the estimate [m/s^3]: each period's change enters the tilt states as a
    tilt-rate disturbance Delta d / (g dt), which the tube's W must cover (docs/parameters.md)."""
    delay_compensation: float
    """Latency from the state measurement to the command taking effect that the controller predicts
    over [s] (0 = none): the MPC starts from the state predicted at the time its command applies."""
    hold_kp: float
    """Position-hold gain [1/s^2] of the PD law used before the landing is enabled."""
    hold_kd: float
    """Position-hold velocity gain [1/s]."""
    hold_tilt_tau: float
    """Time constant of the tilt states of the position hold [s]."""
    thrust_estimate: bool
    """Estimate the thrust gain (thrust obtained over thrust commanded, the thrust-to-weight error of
    ``[vehicle]``) in flight and use it in the thrust map and the thrust model
    (:mod:`rvhmpc.control.thrust_estimator`); the vertical disturbance estimate is then off."""
    thrust_estimate_tau: float
    """Time constant of the thrust-gain filter [s]."""
    thrust_gain_bounds: tuple[float, float]
    """Bounds (k_min, k_max) of the thrust-gain estimate [-] (1 = the model)."""
    thrust_gain_rate_max: float
    """Bound on the change rate of the thrust-gain estimate [1/s]."""

    def __post_init__(self) -> None:
        _positive("max_yaw_rate", self.max_yaw_rate)
        _positive("yaw_kp/yaw_kd", self.yaw_kp, self.yaw_kd, allow_zero=True)
        if self.tilt_model not in TILT_MODELS:
            raise ConfigError(f"tilt_model: must be one of {TILT_MODELS}, got {self.tilt_model!r}")
        if self.tilt_reference not in TILT_REFERENCES:
            raise ConfigError(
                f"tilt_reference: must be one of {TILT_REFERENCES}, got {self.tilt_reference!r}"
            )
        if not (self.disturbance_observer_tau == 0 or 0.05 <= self.disturbance_observer_tau <= 10):
            raise ConfigError(
                "disturbance_observer_tau: must be 0 (off) or in [0.05, 10] s, "
                f"got {self.disturbance_observer_tau}"
            )
        if not (0 <= self.drag_rate < 5 and 0 <= self.drag_rate_z < 5):
            raise ConfigError("drag_rate/drag_rate_z: must be in [0, 5) 1/s")
        if not (0 <= self.rate_time_constant < 0.05):
            raise ConfigError("rate_time_constant: must be in [0, 0.05) s (below the control period)")
        _positive("disturbance_max", self.disturbance_max)
        _positive("disturbance_rate_max", self.disturbance_rate_max)
        if not (0 <= self.delay_compensation < 1):
            raise ConfigError(f"delay_compensation: must be in [0, 1) s, got {self.delay_compensation}")
        _positive("hold_kp/hold_kd/hold_tilt_tau", self.hold_kp, self.hold_kd, self.hold_tilt_tau)
        if not isinstance(self.thrust_estimate, bool):
            raise ConfigError(f"thrust_estimate: must be true or false, got {self.thrust_estimate!r}")
        if not (0.1 <= self.thrust_estimate_tau <= 20):
            raise ConfigError(f"thrust_estimate_tau: must be in [0.1, 20] s, got {self.thrust_estimate_tau}")
        lo, hi = self.thrust_gain_bounds
        if not (0.2 <= lo < 1 < hi <= 5):
            raise ConfigError(
                f"thrust_gain_bounds: need 0.2 <= k_min < 1 < k_max <= 5, got {self.thrust_gain_bounds}"
            )
        _positive("thrust_gain_rate_max", self.thrust_gain_rate_max)


@dataclass(frozen=True)
class MissionConfig:
    """The landing pilot's phases (see :mod:`rvhmpc.mission`): approach, commit, go-around."""

    approach_height: float
    """Height above the predicted deck centre that the approach heads for [m] (world z)."""
    approach_speed: float
    """Largest horizontal speed of the approach [m/s]."""
    go_around_steps: int
    """Consecutive landing steps with no feasible horizon (safe input) after which the pilot goes
    around (back to the approach, then commits again); 0 = never."""
    max_state_age: float
    """A vehicle state older than this at a step is stale [s]: the step is a dropout."""
    max_dropout_steps: int
    """Steps a dropout (no valid, fresh vehicle state) re-sends the previous command; after that the
    pilot commands a blind hover (hover thrust, zero body rates) until a state arrives."""
    deck_lost_time: float
    """No deck measurement fused for this long [s] while landing is a lost deck (a camera that has not
    re-acquired the board): the pilot goes around, and does not commit again until one is fused; 0 =
    never. Applies to the deck EKF (``deck.use_ekf``), which predicts through shorter gaps."""
    descent: str
    """Reference of the final descent: "normal" (every candidate plan closes on the deck along its normal
    at the landing speed over its time to go, :func:`rvhmpc.platform.reference.descent_slope`) or "none"
    (the paper's: the reference sits on the deck at every stage)."""
    observe_time: float
    """Deck observation by the pilot's deck predictor before the engage [s] (a simulation: the motion
    capture streams before the vehicle is asked to land; a flight observes ``bridge.observe_time`` before it
    takes the vehicle instead). :class:`rvhmpc.mission.schedule.Schedule`."""
    hover_time: float
    """Position hold before the landing is engaged [s]: the disturbance estimate converges, as in the
    paper's experiments where the vehicle is flown to a hover above the platform first."""
    t_max: float
    """Longest landing after the engage [s]: no touchdown by then ends the run (never feasible when the
    pilot never committed, else a timeout; a flight aborts)."""

    def __post_init__(self) -> None:
        if not (0.2 <= self.approach_height <= 10):
            raise ConfigError(f"approach_height: must be in [0.2, 10] m, got {self.approach_height}")
        if not (0.1 <= self.approach_speed <= 10):
            raise ConfigError(f"approach_speed: must be in [0.1, 10] m/s, got {self.approach_speed}")
        if not (0 < self.max_state_age <= 5):
            raise ConfigError(f"max_state_age: must be in (0, 5] s, got {self.max_state_age}")
        if isinstance(self.max_dropout_steps, bool) or self.max_dropout_steps < 0:
            raise ConfigError(f"max_dropout_steps: must be an integer >= 0, got {self.max_dropout_steps}")
        if not (0 <= self.deck_lost_time <= 60):
            raise ConfigError(f"deck_lost_time: must be in [0, 60] s (0 = never), got {self.deck_lost_time}")
        if self.descent not in DESCENTS:
            raise ConfigError(f"descent: must be one of {DESCENTS}, got {self.descent!r}")
        if isinstance(self.go_around_steps, bool) or self.go_around_steps < 0:
            raise ConfigError(f"go_around_steps: must be an integer >= 0, got {self.go_around_steps}")
        if not (0 <= self.hover_time <= 60):
            raise ConfigError("hover_time: must be in [0, 60] s")
        if not (0 <= self.observe_time <= 600):
            raise ConfigError("observe_time: must be in [0, 600] s")
        if not (self.t_max > 0 and math.isfinite(self.t_max)):
            raise ConfigError("t_max: must be > 0")
