"""Value types shared by every layer: the vehicle state, the command, the deck state, the reference.

Frames and conventions (see :mod:`rvhmpc.rotations`)
----------------------------------------------------
* World frame: ENU-like, z up. Body frame: FLU (x forward, y left, z up). These are RotorPy's frames
  too, so positions, velocities and body rates pass between RotorPy and this package unchanged.
* Attitude: Euler triple ``(phi, theta, psi)`` = (roll, pitch, yaw) with
  ``R = Rz(psi) @ Ry(theta) @ Rx(phi)`` mapping body vectors into the world frame.
* Quaternions are scalar-last ``[x, y, z, w]``, the order of both RotorPy's state ``'q'`` and scipy's
  ``Rotation.from_quat`` / ``as_quat``. (MAVLink uses ``[w, x, y, z]``: see :mod:`rvhmpc.bridge`.)
* Body rates ``(p, q, r)`` are the angular velocity in the body frame [rad/s] (RotorPy's ``'w'``).
  For small angles ``p ~ phi_dot`` and ``q ~ theta_dot``; a positive ``q`` pitches the nose down and
  tilts the thrust towards +x. The exact map is :func:`rvhmpc.rotations.euler_rates_to_body_rates`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rvhmpc.constants import GRAVITY
from rvhmpc.rotations import euler_rates_to_body_rates, euler_to_matrix

__all__ = ["Command", "DeckMeasurement", "DeckState", "LandingReference", "VehicleState"]

QUATERNION_NORM_TOL = 1e-6
"""Allowed deviation of a quaternion's norm from 1 before :class:`VehicleState` rejects it."""

ATTITUDE_CONSISTENCY_TOL = 1e-6
"""Max. entry-wise difference of the rotation matrices from ``euler`` and ``quaternion`` [-]."""

_EULER_SEQ = "xyz"  # scipy extrinsic x-y-z, i.e. R = Rz(psi) Ry(theta) Rx(phi)


def _vector(owner: str, name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    """Copy ``value`` into a read-only float vector of length ``size`` or raise naming the field."""
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise ValueError(f"{owner}.{name} must have shape ({size},), got {np.shape(value)}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class VehicleState:
    """Full rigid-body state of the multirotor at time ``t``.

    The arrays are copied on construction and made read-only; equality is identity (``eq=False``)
    because element-wise array comparison has no single truth value. ``euler`` and ``quaternion`` describe the
    same attitude (checked to :data:`ATTITUDE_CONSISTENCY_TOL`); build a state from one of them with
    :meth:`from_euler` or :meth:`from_quaternion`.

    Attributes
    ----------
    t : float  [s]
    position : (3,) ndarray  [m]
        Centre of mass in the world frame.
    velocity : (3,) ndarray  [m/s]
        Centre-of-mass velocity in the world frame.
    euler : (3,) ndarray  [rad]
        (roll phi, pitch theta, yaw psi), ``R = Rz(psi) Ry(theta) Rx(phi)``.
    body_rates : (3,) ndarray  [rad/s]
        (p, q, r), angular velocity in the body frame (FLU).
    quaternion : (4,) ndarray
        Unit quaternion of the same attitude, scalar-last ``[x, y, z, w]``.
    """

    t: float
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    euler: NDArray[np.float64]
    body_rates: NDArray[np.float64]
    quaternion: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", float(self.t))
        if not math.isfinite(self.t):
            raise ValueError(f"VehicleState.t must be finite, got {self.t!r}")
        sizes = (("position", 3), ("velocity", 3), ("euler", 3), ("body_rates", 3), ("quaternion", 4))
        for name, size in sizes:
            arr = _vector("VehicleState", name, getattr(self, name), size)
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"VehicleState.{name} must be finite, got {arr}")
            object.__setattr__(self, name, arr)
        norm = float(np.linalg.norm(self.quaternion))
        if abs(norm - 1.0) > QUATERNION_NORM_TOL:
            raise ValueError(f"VehicleState.quaternion must have unit norm, got norm {norm:.9f}")
        r_euler = Rotation.from_euler(_EULER_SEQ, self.euler).as_matrix()
        r_quat = Rotation.from_quat(self.quaternion).as_matrix()
        if np.max(np.abs(r_euler - r_quat)) > ATTITUDE_CONSISTENCY_TOL:
            raise ValueError("VehicleState.euler and VehicleState.quaternion describe different attitudes")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_euler(
        cls,
        t: float,
        position: ArrayLike,
        velocity: ArrayLike,
        euler: ArrayLike,
        body_rates: ArrayLike = (0.0, 0.0, 0.0),
    ) -> VehicleState:
        """State whose quaternion is computed from ``euler`` (phi, theta, psi) [rad]."""
        euler_arr = np.asarray(euler, dtype=float).reshape(-1)
        quat = Rotation.from_euler(_EULER_SEQ, euler_arr).as_quat()
        return cls(t, position, velocity, euler_arr, body_rates, quat)

    @classmethod
    def from_quaternion(
        cls,
        t: float,
        position: ArrayLike,
        velocity: ArrayLike,
        quaternion: ArrayLike,
        body_rates: ArrayLike = (0.0, 0.0, 0.0),
    ) -> VehicleState:
        """State whose Euler angles are computed from a scalar-last quaternion ``[x, y, z, w]``.

        The quaternion is normalised first. Euler angles are returned in scipy's principal ranges
        (phi, psi in [-pi, pi], theta in [-pi/2, pi/2]).
        """
        quat = np.asarray(quaternion, dtype=float).reshape(-1)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or np.linalg.norm(quat) == 0.0:
            raise ValueError(f"VehicleState.quaternion must be a finite non-zero (4,) vector, got {quat}")
        rot = Rotation.from_quat(quat)
        return cls(t, position, velocity, rot.as_euler(_EULER_SEQ), body_rates, rot.as_quat())

    @classmethod
    def hover(cls, position: ArrayLike, yaw: float = 0.0, t: float = 0.0) -> VehicleState:
        """Level, motionless state at ``position`` [m] with heading ``yaw`` [rad]."""
        return cls.from_euler(t, position, np.zeros(3), (0.0, 0.0, yaw))

    # ------------------------------------------------------------------ derived quantities
    @property
    def rotation(self) -> NDArray[np.float64]:
        """(3, 3) ndarray -- body-to-world rotation R = Rz(psi) Ry(theta) Rx(phi)."""
        return Rotation.from_quat(self.quaternion).as_matrix()

    @property
    def thrust_axis(self) -> NDArray[np.float64]:
        """(3,) ndarray -- body z axis b3 = R[:, 2] in the world frame."""
        return self.rotation[:, 2]

    @property
    def roll(self) -> float:
        """phi [rad]."""
        return float(self.euler[0])

    @property
    def pitch(self) -> float:
        """theta [rad]."""
        return float(self.euler[1])

    @property
    def yaw(self) -> float:
        """psi [rad]."""
        return float(self.euler[2])


@dataclass(frozen=True, eq=False)
class Command:
    """One control command, held by the plant for a control period.

    Both representations are carried because the plants consume different ones: the
    :class:`~rvhmpc.plants.LinearPlant` integrates eq. (11) with ``axis_inputs``; the
    :class:`~rvhmpc.plants.RotorPyPlant` (and a real vehicle) take ``thrust`` and ``body_rates``.
    Use :meth:`from_axis_inputs` to build a consistent pair.

    Attributes
    ----------
    thrust : float  [N]
        Collective thrust along body +z.
    body_rates : (3,) ndarray  [rad/s]
        Commanded (p, q, r) in the body frame (FLU).
    axis_inputs : (3,) ndarray  [rad/s, rad/s, m/s^2]
        Inputs of the decoupled linear model, eq. (11): (theta_dot, phi_dot, a_z) with
        ``a_z = thrust / m - g``. Note the order: the x-axis input (pitch rate) comes first.
    """

    thrust: float
    body_rates: NDArray[np.float64]
    axis_inputs: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "thrust", float(self.thrust))
        object.__setattr__(self, "body_rates", _vector("Command", "body_rates", self.body_rates, 3))
        object.__setattr__(self, "axis_inputs", _vector("Command", "axis_inputs", self.axis_inputs, 3))

    @classmethod
    def from_axis_inputs(
        cls,
        axis_inputs: ArrayLike,
        mass: float,
        *,
        yaw_rate: float = 0.0,
        euler: ArrayLike | None = None,
        gravity: float = GRAVITY,
    ) -> Command:
        """Command from the linear-model inputs of eq. (11).

        Parameters
        ----------
        axis_inputs : (3,) array_like  [rad/s, rad/s, m/s^2]
            (theta_dot, phi_dot, a_z).
        mass : float  [kg]
        yaw_rate : float  [rad/s]
            psi_dot (from the separate yaw controller).
        euler : (3,) array_like  [rad], optional
            Current attitude. If given, the Euler rates (phi_dot, theta_dot, psi_dot) are mapped to body
            rates exactly with :func:`euler_rates_to_body_rates`; otherwise the hover approximation
            ``(p, q, r) = (phi_dot, theta_dot, psi_dot)`` of eq. (11) is used.
        gravity : float  [m/s^2]

        Returns
        -------
        Command
            ``thrust = mass * (gravity + a_z)`` (hover linearisation, no tilt compensation).
        """
        u = np.asarray(axis_inputs, dtype=float).reshape(-1)
        if u.shape != (3,):
            raise ValueError(f"Command.axis_inputs must have shape (3,), got {np.shape(axis_inputs)}")
        theta_dot, phi_dot, a_z = (float(v) for v in u)
        euler_rates = np.array([phi_dot, theta_dot, float(yaw_rate)])
        rates = euler_rates if euler is None else euler_rates_to_body_rates(euler, euler_rates)
        return cls(thrust=mass * (gravity + a_z), body_rates=rates, axis_inputs=u)


@dataclass(frozen=True)
class DeckState:
    """Pose and rates of the landing deck at time ``t``.

    Attributes
    ----------
    t : float  [s]
    position : (3,) ndarray  [m]
        Deck centre (the touchdown point) in the world frame.
    velocity : (3,) ndarray  [m/s]
    euler : (3,) ndarray  [rad]
        (roll, pitch, yaw), convention of this module.
    euler_rate : (3,) ndarray  [rad/s]
    """

    t: float
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    euler: NDArray[np.float64]
    euler_rate: NDArray[np.float64]

    @property
    def rotation(self) -> NDArray[np.float64]:
        """(3, 3) body-to-world rotation of the deck."""
        return euler_to_matrix(self.euler)

    @property
    def normal(self) -> NDArray[np.float64]:
        """(3,) unit deck normal in the world frame (deck body z axis)."""
        return self.rotation[:, 2]


@dataclass(frozen=True, eq=False)
class DeckMeasurement:
    """One measurement of the deck pose (motion capture, a vision system, a MAVLink stream).

    Attributes
    ----------
    t : float  [s]
        Measurement time.
    position : (3,) ndarray  [m]
        Deck centre, world frame (NaN entries mark an invalid measurement; the estimator rejects it).
    euler : (3,) ndarray  [rad]
        (roll, pitch, yaw), the convention of :mod:`rvhmpc.rotations`.
    covariance : (6, 6) ndarray or None  [m^2, m rad, rad^2]
        Covariance of (position, euler) of this measurement (a camera's follows its detection); None: the
        estimator's configured noise (``ekf.position_std`` / ``ekf.angle_std``).
    """

    t: float
    position: NDArray[np.float64]
    euler: NDArray[np.float64]
    covariance: NDArray[np.float64] | None = None


@dataclass(frozen=True, eq=False)
class LandingReference:
    """Reference trajectory r(k + j), j = 0..N, of the three decoupled axis models.

    Attributes
    ----------
    t : (N+1,) ndarray  [s]
        Times of the predicted deck states.
    x : (N+1, 3) ndarray  [m, m/s, rad]
        [p_x, v_x, theta_ref] for axis model 1 (eq. 9a).
    y : (N+1, 3) ndarray  [m, m/s, rad]
        [p_y, v_y, phi_ref] for axis model 2 (eq. 9b).
    z : (N+1, 2) ndarray  [m, m/s]
        [p_z, v_z] for axis model 3 (eq. 9c).
    yaw : (N+1,) ndarray  [rad]
        Deck yaw for the separate yaw controller, unwrapped along the horizon (first value as given).
    yaw_rate : (N+1,) ndarray  [rad/s]
        Deck yaw rate (the yaw loop's feed-forward).
    normal : (N+1, 3) ndarray  [-]
        Deck normal n of each sample.
    v_z_land : float  [m/s]
        Landing speed along n used.
    h_gear : float  [m]
        Centre-of-mass height above the deck along n used.
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    yaw: NDArray[np.float64]
    yaw_rate: NDArray[np.float64]
    normal: NDArray[np.float64]
    v_z_land: float
    h_gear: float

    @property
    def n_max(self) -> int:
        """Longest horizon N the reference covers (number of samples - 1)."""
        return int(self.t.size - 1)

    @property
    def position(self) -> NDArray[np.float64]:
        """(N+1, 3) reference positions [m]."""
        return np.column_stack([self.x[:, 0], self.y[:, 0], self.z[:, 0]])

    @property
    def velocity(self) -> NDArray[np.float64]:
        """(N+1, 3) reference velocities [m/s]."""
        return np.column_stack([self.x[:, 1], self.y[:, 1], self.z[:, 1]])

    def axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The per-axis references (x, y, z) in the order of the axis models 1, 2, 3."""
        return self.x, self.y, self.z
