"""Physical parameters of the simulated multirotor (a Holybro X500-like quadrotor).

The defaults follow PX4's public Gazebo model of the Holybro X500 (the vehicle of the paper's hardware
experiment, Section V-D): mass, inertia, arm length, rotor thrust and moment coefficients, maximum rotor
speed and motor time constant. Values that model does not provide (aerodynamic drag, landing-gear foot
points, the body-rate gain of the simulated inner loop) are *our* choices and are documented where each
field is declared.

Frames: body frame FLU (x forward, y left, z up), world frame ENU-like (z up), as in RotorPy and
:mod:`rvhmpc.platform.state`.

Rotor layout (X configuration, seen from above, FLU body frame)::

           +x (front)
     r1 (CW)     r2 (CCW)
          \\     /
           \\   /
            CoM ----> -y (right)
           /   \\
          /     \\
     r4 (CCW)    r3 (CW)

r1 = front-left, r2 = front-right, r3 = rear-right, r4 = rear-left, each at ``arm_length`` from the
centre of mass on the body diagonals. This is the spin pattern of the PX4 quad-X airframe (front-right
and rear-left CCW, front-left and rear-right CW). A rotor spinning clockwise seen from above has angular
velocity along -z and exerts a reaction (drag) torque along +z on the body, so RotorPy's
``rotor_directions`` entry, which multiplies ``k_m * omega**2`` about body +z, is +1 for CW rotors and -1
for CCW rotors.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.models import GRAVITY

__all__ = ["GRAVITY", "VehicleParams", "X500_FOOT_POINTS"]

logger = logging.getLogger(__name__)

# GRAVITY [m/s^2] is the package-wide value of rvhmpc.models (9.81), equal to the value hard-coded in
# RotorPy's Multirotor, so the linear and the RotorPy plant share one g.

_SQRT_HALF = math.sqrt(0.5)

X500_FOOT_POINTS: tuple[tuple[float, float, float], ...] = (
    (0.15, 0.15, -0.20),
    (0.15, -0.15, -0.20),
    (-0.15, -0.15, -0.20),
    (-0.15, 0.15, -0.20),
)
"""Landing-gear contact points [m] in the body frame (FLU), relative to the centre of mass.

Our choice (not from the PX4 model): four feet at the corners of a 0.30 m x 0.30 m square, 0.20 m below
the centre of mass, approximating the X500's two skids by their four end points.
"""


def _positive(name: str, value: float, *, allow_zero: bool = False) -> None:
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"VehicleParams.{name} must be finite and {bound}, got {value!r}")


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body, rotor and inner-loop parameters of a quadrotor in X configuration.

    Every field is a scalar or a tuple so that instances are hashable and truly immutable; the array
    views are exposed as properties. Change a field with :func:`dataclasses.replace`.

    Attributes
    ----------
    mass : float  [kg]
        Total take-off mass (PX4 X500 model: 2.064 kg).
    inertia_diag : (3,) tuple of float  [kg m^2]
        Principal moments of inertia (Ixx, Iyy, Izz) about the body axes; products of inertia are zero.
    arm_length : float  [m]
        Distance from the centre of mass to each rotor hub, in the body x-y plane.
    k_eta : float  [N / (rad/s)^2]
        Rotor thrust coefficient, thrust = k_eta * omega^2 (PX4 ``motorConstant``).
    k_m : float  [N m / (rad/s)^2]
        Rotor drag-torque coefficient, torque = k_m * omega^2 (PX4 ``momentConstant`` 0.016 m times k_eta).
    rotor_speed_min, rotor_speed_max : float  [rad/s]
        Rotor speed limits (PX4 ``maxRotVelocity`` = 1000 rad/s).
    tau_m : float  [s]
        First-order motor time constant (PX4 ``timeConstantUp``).
    rotor_radius : float  [m]
        Propeller radius (10 inch propellers); used only by RotorPy's drawing utilities.
    drag_coefficients : (3,) tuple of float  [N / (m/s)^2]
        Quadratic parasitic drag of the frame along body x, y, z (RotorPy ``c_Dx, c_Dy, c_Dz``). Our
        estimate 0.5 * rho * C_d * A with rho = 1.225 kg/m^3, C_d ~ 1 and frontal / top areas of about
        0.05 / 0.10 m^2.
    k_d : float  [N / (rad/s * m/s)]
        Rotor drag (H-force) coefficient, in-plane force per rotor = -k_d * omega * v_air. Our choice: at
        hover (omega ~ 770 rad/s) the four rotors give a linear drag of 4 k_d omega ~ 0.62 N/(m/s), i.e.
        a horizontal drag rate of ~0.3 1/s.
    k_z : float  [N / (rad/s * m/s)]
        Induced-inflow coefficient (vertical counterpart of ``k_d``), our choice, equal to ``k_d``.
    k_h : float  [N / (m/s)^2]
        Translational-lift coefficient. Not identified for the X500: zero.
    k_flap : float  [N m / (rad/s * m/s)]
        Blade-flapping moment coefficient. Not identified for the X500: zero.
    motor_noise_std : float  [rad/s]
        Standard deviation of the white noise added to the rotor speeds each physics step.
    k_w : (3,) tuple of float  [1/s]
        Proportional gains (roll, pitch, yaw) of RotorPy's body-rate loop for the ``cmd_ctbr``
        abstraction, ``wdot_cmd = -k_w * (w - w_cmd)`` element-wise (RotorPy multiplies by ``k_w``, so a
        (3,) array broadcasts). RotorPy's default, 1 1/s, gives a rate time constant of about 1 s, far too
        slow for 20 Hz commands. With the 12.5 ms motor lag the loop ``tau_m s^2 + s + k_w`` has damping
        ratio ~0.7 at k_w = 1 / (2 tau_m) = 40 1/s, which we use for roll and pitch: measured 63 % rise
        time of a pitch-rate step ~30 ms, overshoot ~6 %, 96 % of the step reached after one 50 ms control
        period (physics step 4 ms; see ``tests/test_rotorpy_plant.py``). The residual steady-state error
        (~1 % at 1 rad/s) comes from the rotor-drag damping moment, which the P loop does not integrate
        out. Yaw gets 20 1/s (63 % rise ~60 ms): the drag-torque coefficient ``k_m / k_eta`` = 0.016 m
        makes yaw authority small, so a stiffer yaw loop saturates the rotors sooner and steals thrust.
    max_body_rates : (3,) tuple of float  [rad/s]
        Limits |p|, |q|, |r| applied to body-rate commands (PX4 defaults ``MC_ROLLRATE_MAX`` =
        ``MC_PITCHRATE_MAX`` = 220 deg/s, ``MC_YAWRATE_MAX`` = 200 deg/s).
    foot_points : (k, 3) tuple of tuples  [m]
        Landing-gear contact points in the body frame, see :data:`X500_FOOT_POINTS`.
    aero : bool
        Whether RotorPy computes the aerodynamic forces (drag terms above). Wind acts only through them.
    """

    mass: float = 2.064
    inertia_diag: tuple[float, float, float] = (0.0217, 0.0217, 0.04)
    arm_length: float = 0.174
    k_eta: float = 8.54858e-6
    k_m: float = 0.016 * 8.54858e-6
    rotor_speed_min: float = 0.0
    rotor_speed_max: float = 1000.0
    tau_m: float = 0.0125
    rotor_radius: float = 0.127
    drag_coefficients: tuple[float, float, float] = (0.03, 0.03, 0.06)
    k_d: float = 2.0e-4
    k_z: float = 2.0e-4
    k_h: float = 0.0
    k_flap: float = 0.0
    motor_noise_std: float = 0.0
    k_w: tuple[float, float, float] = (40.0, 40.0, 20.0)
    max_body_rates: tuple[float, float, float] = (
        math.radians(220.0),
        math.radians(220.0),
        math.radians(200.0),
    )
    foot_points: tuple[tuple[float, float, float], ...] = field(default=X500_FOOT_POINTS)
    aero: bool = True

    def __post_init__(self) -> None:
        for name in ("mass", "arm_length", "k_eta", "rotor_speed_max", "tau_m", "rotor_radius"):
            _positive(name, float(getattr(self, name)))
        for name in ("k_m", "rotor_speed_min", "k_d", "k_z", "k_h", "k_flap", "motor_noise_std"):
            _positive(name, float(getattr(self, name)), allow_zero=True)
        if self.rotor_speed_min >= self.rotor_speed_max:
            raise ValueError(
                f"VehicleParams.rotor_speed_min ({self.rotor_speed_min}) must be below "
                f"rotor_speed_max ({self.rotor_speed_max})"
            )
        vector_fields = (
            ("inertia_diag", False),
            ("drag_coefficients", True),
            ("k_w", False),
            ("max_body_rates", False),
        )
        for name, allow_zero in vector_fields:
            values = tuple(float(v) for v in getattr(self, name))
            if len(values) != 3:
                raise ValueError(f"VehicleParams.{name} must have 3 entries, got {len(values)}")
            for i, v in enumerate(values):
                _positive(f"{name}[{i}]", v, allow_zero=allow_zero)
            object.__setattr__(self, name, values)
        feet = tuple(tuple(float(c) for c in p) for p in self.foot_points)
        if len(feet) == 0 or any(len(p) != 3 for p in feet):
            raise ValueError("VehicleParams.foot_points must be a non-empty sequence of 3-vectors")
        if not all(math.isfinite(c) for p in feet for c in p):
            raise ValueError("VehicleParams.foot_points must be finite")
        object.__setattr__(self, "foot_points", feet)
        if self.hover_thrust >= self.max_thrust:
            raise ValueError(
                f"VehicleParams: hover thrust {self.hover_thrust:.2f} N exceeds the maximum thrust "
                f"{self.max_thrust:.2f} N (check mass, k_eta and rotor_speed_max)"
            )

    # ------------------------------------------------------------------ derived quantities
    @property
    def inertia(self) -> NDArray[np.float64]:
        """(3, 3) ndarray  [kg m^2] -- body-frame inertia matrix."""
        return np.diag(np.asarray(self.inertia_diag, dtype=float))

    @property
    def max_thrust(self) -> float:
        """Maximum collective thrust 4 k_eta omega_max^2 [N] (~34.2 N for the defaults)."""
        return 4.0 * self.k_eta * self.rotor_speed_max**2

    @property
    def hover_thrust(self) -> float:
        """Collective thrust m g that balances gravity [N]."""
        return self.mass * GRAVITY

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at which the four rotors together produce :attr:`hover_thrust` [rad/s]."""
        return math.sqrt(self.hover_thrust / (4.0 * self.k_eta))

    @property
    def thrust_to_weight(self) -> float:
        """Ratio :attr:`max_thrust` / :attr:`hover_thrust` [-]."""
        return self.max_thrust / self.hover_thrust

    @property
    def rotor_positions(self) -> NDArray[np.float64]:
        """(4, 3) ndarray  [m] -- hub positions r1..r4 in the body frame (see the module docstring)."""
        d = self.arm_length * _SQRT_HALF
        return np.array([[d, d, 0.0], [d, -d, 0.0], [-d, -d, 0.0], [-d, d, 0.0]])

    @property
    def rotor_directions(self) -> NDArray[np.float64]:
        """(4,) ndarray -- sign of each rotor's drag torque about body +z (+1 CW, -1 CCW seen from above)."""
        return np.array([1.0, -1.0, 1.0, -1.0])

    @property
    def foot_points_body(self) -> NDArray[np.float64]:
        """(k, 3) ndarray  [m] -- landing-gear contact points in the body frame."""
        return np.asarray(self.foot_points, dtype=float)

    @property
    def gear_height(self) -> float:
        """Height of the centre of mass above the lowest foot point when level [m] (0.20 m by default)."""
        return float(-self.foot_points_body[:, 2].min())

    # ------------------------------------------------------------------ RotorPy
    def to_rotorpy_params(self) -> dict[str, Any]:
        """Build the ``quad_params`` dictionary that ``rotorpy.vehicles.multirotor.Multirotor`` reads.

        Returns
        -------
        dict
            Every key RotorPy's ``Multirotor`` reads (checked against rotorpy 3.0): inertial (``mass``,
            ``Ixx`` .. ``Iyz``), geometric (``num_rotors``, ``rotor_pos`` as a dict ``r1``..``r4`` of (3,)
            arrays [m], ``rotor_directions``, ``rotor_radius``, ``rI``), aerodynamic (``c_Dx/y/z``,
            ``k_d``, ``k_z``, ``k_h``, ``k_flap``), rotor (``k_eta``, ``k_m``), motor (``tau_m``,
            ``rotor_speed_min/max``, ``motor_noise_std``) and inner-loop gains (``k_w``; ``k_v``,
            a (3,) array of per-axis gains; ``k_v``, ``kp_att``, ``kd_att`` are RotorPy's hummingbird
            values, unused by ``cmd_ctbr``).
            ``motor_noise_std`` is set to 0 here because :class:`~rvhmpc.plants.RotorPyPlant` adds
            the motor noise itself from a seeded generator.
        """
        ixx, iyy, izz = self.inertia_diag
        cdx, cdy, cdz = self.drag_coefficients
        positions = self.rotor_positions
        return {
            "mass": self.mass,
            "Ixx": ixx,
            "Iyy": iyy,
            "Izz": izz,
            "Ixy": 0.0,
            "Iyz": 0.0,
            "Ixz": 0.0,
            "num_rotors": 4,
            "rotor_radius": self.rotor_radius,
            "rotor_pos": {f"r{i + 1}": positions[i].copy() for i in range(4)},
            "rotor_directions": self.rotor_directions,
            "rI": np.zeros(3),
            "c_Dx": cdx,
            "c_Dy": cdy,
            "c_Dz": cdz,
            "k_eta": self.k_eta,
            "k_m": self.k_m,
            "k_d": self.k_d,
            "k_z": self.k_z,
            "k_h": self.k_h,
            "k_flap": self.k_flap,
            "tau_m": self.tau_m,
            "rotor_speed_min": self.rotor_speed_min,
            "rotor_speed_max": self.rotor_speed_max,
            "motor_noise_std": 0.0,
            "k_w": np.asarray(self.k_w, dtype=float),
            "k_v": 10.0,
            "kp_att": 544.0,
            "kd_att": 46.64,
        }
