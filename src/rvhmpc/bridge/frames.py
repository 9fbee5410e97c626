"""Frames of PX4/MAVLink and of rvhmpc, and the conversions between them.

rvhmpc (:mod:`rvhmpc.types`, :mod:`rvhmpc.rotations`)
    World ENU-like (x east, y north, z up); body FLU (x forward, y left, z up); quaternions scalar-last
    ``[x, y, z, w]`` (scipy, RotorPy); Euler (roll phi, pitch theta, yaw psi) with
    ``R = Rz(psi) Ry(theta) Rx(phi)`` body-to-world. A positive pitch puts the nose *down*.
PX4 / MAVLink
    Local world NED (x north, y east, z down); body FRD (x forward, y right, z down); the ``q`` fields
    of ODOMETRY, ATT_POS_MOCAP, ATTITUDE_QUATERNION (q1..q4) and SET_ATTITUDE_TARGET are scalar-first
    ``[w, x, y, z]`` and rotate FRD body vectors into NED. A positive pitch puts the nose *up*.

The maps (the REP-103 convention MAVROS uses between ROS ENU and PX4 NED):

* world: ``p_ned = T p_enu`` with ``T = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]`` (swap x and y, negate z);
  T is a proper rotation (180 deg about (1, 1, 0) / sqrt 2) and its own inverse;
* body: ``v_frd = D v_flu`` with ``D = diag(1, -1, -1)`` (180 deg about the forward axis), its own
  inverse;
* attitude: ``R_ned_frd = T R_enu_flu D``. In Euler angles (both ZYX) this is
  ``(phi, theta, psi)_ned = (phi, -theta, pi/2 - psi)_enu``: a pure ENU yaw of +90 deg (nose north) is
  the NED identity; a nose-down pitch of +10 deg in FLU is -10 deg in FRD; roll keeps its sign;
* body rates: ``(p, q, r)_frd = (p, -q, -r)_flu``; world velocities map like positions.

Every function accepts a (3,) vector or an (n, 3) stack and returns float arrays; quaternions returned
towards MAVLink are normalised and have ``w >= 0`` (the same rotation as ``-q``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = [
    "BODY_FLU_TO_FRD",
    "WORLD_ENU_TO_NED",
    "attitude_from_mavlink",
    "attitude_to_mavlink",
    "body_from_frd",
    "body_to_frd",
    "deck_measurement",
    "euler_from_ned",
    "euler_to_ned",
    "measurement_finite",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "vehicle_state_from_ned",
    "vehicle_state_to_ned",
    "world_from_ned",
    "world_to_ned",
]

WORLD_ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""T: ENU world coordinates -> NED world coordinates (T = T^T = T^-1)."""
WORLD_ENU_TO_NED.flags.writeable = False

BODY_FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])
"""D: FLU body coordinates -> FRD body coordinates (D = D^T = D^-1)."""
BODY_FLU_TO_FRD.flags.writeable = False

QUATERNION_MIN_NORM = 1e-9
"""Quaternions shorter than this cannot be normalised (rejected with ValueError)."""


def _vec3(name: str, v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=float)
    if a.shape[-1:] != (3,) or a.ndim > 2:
        raise ValueError(f"{name}: expected a (3,) vector or an (n, 3) stack, got shape {a.shape}")
    return a


def world_to_ned(v: ArrayLike) -> NDArray[np.float64]:
    """ENU world vector(s) (position [m] or velocity [m/s]) -> NED: ``(y, x, -z)``."""
    return _vec3("v", v) @ WORLD_ENU_TO_NED.T


def world_from_ned(v: ArrayLike) -> NDArray[np.float64]:
    """NED world vector(s) -> ENU: ``(y, x, -z)`` (the same map, T is its own inverse)."""
    return _vec3("v", v) @ WORLD_ENU_TO_NED.T


def body_to_frd(v: ArrayLike) -> NDArray[np.float64]:
    """FLU body vector(s) (e.g. body rates [rad/s]) -> FRD: ``(x, -y, -z)``."""
    return _vec3("v", v) @ BODY_FLU_TO_FRD.T


def body_from_frd(v: ArrayLike) -> NDArray[np.float64]:
    """FRD body vector(s) -> FLU: ``(x, -y, -z)``."""
    return _vec3("v", v) @ BODY_FLU_TO_FRD.T


def _quat(name: str, q: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(q, dtype=float).reshape(-1)
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a finite quaternion of 4 numbers, got {q!r}")
    n = float(np.linalg.norm(a))
    if n < QUATERNION_MIN_NORM:
        raise ValueError(f"{name}: a zero quaternion has no rotation")
    return a / n


def quat_xyzw_to_wxyz(q: ArrayLike) -> NDArray[np.float64]:
    """Scalar-last ``[x, y, z, w]`` (rvhmpc, scipy) -> scalar-first ``[w, x, y, z]`` (MAVLink); same frame."""
    a = np.asarray(q, dtype=float).reshape(4)
    return np.array([a[3], a[0], a[1], a[2]])


def quat_wxyz_to_xyzw(q: ArrayLike) -> NDArray[np.float64]:
    """Scalar-first ``[w, x, y, z]`` (MAVLink) -> scalar-last ``[x, y, z, w]``; no frame change."""
    a = np.asarray(q, dtype=float).reshape(4)
    return np.array([a[1], a[2], a[3], a[0]])


def _canonical(q_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    q = q_wxyz / np.linalg.norm(q_wxyz)
    return -q if q[0] < 0.0 else q


def attitude_to_mavlink(q_xyzw: ArrayLike) -> NDArray[np.float64]:
    """rvhmpc attitude (FLU -> ENU, ``[x, y, z, w]``) -> MAVLink attitude (FRD -> NED, ``[w, x, y, z]``).

    Parameters
    ----------
    q_xyzw : (4,) array_like
        Body-to-world rotation of the project's frames, scalar-last (normalised here).

    Returns
    -------
    (4,) ndarray
        ``R_ned_frd = T R_enu_flu D`` as a unit quaternion ``[w, x, y, z]`` with ``w >= 0``.
    """
    r = Rotation.from_quat(_quat("q_xyzw", q_xyzw)).as_matrix()
    r_ned = WORLD_ENU_TO_NED @ r @ BODY_FLU_TO_FRD
    return _canonical(quat_xyzw_to_wxyz(Rotation.from_matrix(r_ned).as_quat()))


def attitude_from_mavlink(q_wxyz: ArrayLike) -> NDArray[np.float64]:
    """MAVLink attitude (FRD -> NED, ``[w, x, y, z]``) -> rvhmpc attitude (FLU -> ENU, ``[x, y, z, w]``).

    Parameters
    ----------
    q_wxyz : (4,) array_like
        Scalar-first quaternion (normalised here; raises ValueError if zero or non-finite).

    Returns
    -------
    (4,) ndarray
        ``R_enu_flu = T R_ned_frd D``, scalar-last, with ``w >= 0``.
    """
    r = Rotation.from_quat(quat_wxyz_to_xyzw(_quat("q_wxyz", q_wxyz))).as_matrix()
    r_enu = WORLD_ENU_TO_NED @ r @ BODY_FLU_TO_FRD
    q = Rotation.from_matrix(r_enu).as_quat()
    return -q if q[3] < 0.0 else q


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def euler_to_ned(euler: ArrayLike) -> NDArray[np.float64]:
    """Project Euler angles (phi, theta, psi) [rad] -> PX4's (roll, pitch, yaw) [rad] of the same attitude.

    ``(phi, -theta, pi/2 - psi)``, yaw wrapped to [-pi, pi).
    """
    phi, theta, psi = (float(a) for a in np.asarray(euler, dtype=float).reshape(3))
    return np.array([phi, -theta, _wrap(0.5 * math.pi - psi)])


def euler_from_ned(euler_ned: ArrayLike) -> NDArray[np.float64]:
    """PX4's (roll, pitch, yaw) [rad] -> the project's (phi, theta, psi) [rad]; see :func:`euler_to_ned`."""
    phi, theta, psi = (float(a) for a in np.asarray(euler_ned, dtype=float).reshape(3))
    return np.array([phi, -theta, _wrap(0.5 * math.pi - psi)])


def vehicle_state_to_ned(
    state: VehicleState,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """A :class:`VehicleState` in PX4's frames (what an ODOMETRY with a NED velocity carries).

    Returns
    -------
    position_ned : (3,) ndarray  [m]
    velocity_ned : (3,) ndarray  [m/s]
        World-frame velocity (rotate by the attitude for ODOMETRY's FRD body velocity).
    q_wxyz : (4,) ndarray
        FRD -> NED attitude, scalar-first.
    rates_frd : (3,) ndarray  [rad/s]
    """
    return (
        world_to_ned(state.position),
        world_to_ned(state.velocity),
        attitude_to_mavlink(state.quaternion),
        body_to_frd(state.body_rates),
    )


def vehicle_state_from_ned(
    t: float,
    position_ned: ArrayLike,
    velocity_ned: ArrayLike,
    q_wxyz: ArrayLike,
    rates_frd: ArrayLike,
) -> VehicleState:
    """A :class:`VehicleState` (project frames) from PX4's NED position/velocity, FRD attitude and rates.

    Parameters
    ----------
    t : float  [s]
    position_ned : (3,) array_like  [m]
    velocity_ned : (3,) array_like  [m/s]
        World-frame (NED) velocity.
    q_wxyz : (4,) array_like
        FRD -> NED attitude, scalar-first.
    rates_frd : (3,) array_like  [rad/s]

    Raises
    ------
    ValueError
        Non-finite or wrongly shaped input (from :class:`VehicleState`'s own validation).
    """
    return VehicleState.from_quaternion(
        t,
        world_from_ned(position_ned),
        world_from_ned(velocity_ned),
        attitude_from_mavlink(q_wxyz),
        body_from_frd(rates_frd),
    )


_NAN3 = np.full(3, math.nan)


def deck_measurement(t: float, position: ArrayLike, q_xyzw: ArrayLike) -> DeckMeasurement:
    """A deck pose in the project's frames from its position [m] and scalar-last quaternion.

    A non-finite or zero quaternion gives NaN angles (the sample is then not :func:`measurement_finite`).

    Parameters
    ----------
    t : float  [s]
    position : (3,) array_like  [m]
        Deck centre, world ENU.
    q_xyzw : (4,) array_like
        FLU deck body -> ENU world.

    Raises
    ------
    ValueError
        ``position`` is not 3 numbers or ``q_xyzw`` not 4.
    """
    p = np.array(position, dtype=float).reshape(-1)
    q = np.array(q_xyzw, dtype=float).reshape(-1)
    if p.shape != (3,) or q.shape != (4,):
        raise ValueError(f"deck pose: position needs 3 numbers and q 4, got {p.shape} and {q.shape}")
    ok = bool(np.all(np.isfinite(q)) and np.linalg.norm(q) > 1e-9)
    euler = Rotation.from_quat(q).as_euler("xyz") if ok else _NAN3.copy()
    return DeckMeasurement(float(t), p, euler)


def measurement_finite(m: DeckMeasurement) -> bool:
    """True when the time, the position and the angles of a deck pose are all finite."""
    return bool(math.isfinite(m.t) and np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.euler)))
