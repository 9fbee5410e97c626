"""The maps between the vehicle and the decoupled axes of eq. (11) (Sec. IV; see :mod:`rvhmpc.control`).

* :func:`axis_states`: vehicle state -> axis states x1 = (p_x, v_x, theta), x2 = (p_y, v_y, phi),
  x3 = (p_z, v_z), the tilt states in the hover or the flat sense, with the known drag and the
  disturbance estimate folded in;
* :func:`axis_inputs_to_command`: axis inputs (theta_dot, phi_dot, a_z) -> collective thrust and body
  rates (the thrust axis that realises the tilt states at the end of the period);
* :func:`flat_tilt_reference`: the deck tilt of the reference mapped to tilt states;
* :func:`attitude_tilt_reference`: the same with the feed-forward terms of :func:`axis_states`, so the
  tilt states of the reference are those of a thrust axis along the deck normal.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.constants import GRAVITY
from rvhmpc.rotations import axis_from_tilt
from rvhmpc.types import Command, LandingReference, VehicleState

__all__ = [
    "MIN_B3Z",
    "attitude_tilt_reference",
    "axis_inputs_to_command",
    "axis_states",
    "flat_tilt_reference",
]

#: Smallest thrust-axis z component used in divisions (tilts beyond ~78 deg are clamped).
MIN_B3Z = 0.2


def axis_states(
    vehicle: VehicleState,
    a_z: float = 0.0,
    drag_rate: float = 0.0,
    d_hat: NDArray[np.float64] | None = None,
    flat: bool = True,
    g: float = GRAVITY,
) -> dict[str, NDArray[np.float64]]:
    """The axis states of eq. (11), tilt states in the flat sense (module docstring, step 1).

    Parameters
    ----------
    vehicle : VehicleState
    a_z : float  [m/s^2]
        Vertical acceleration of the thrust currently held (the last command; 0 at hover).
    drag_rate : float  [1/s]
        Known linear horizontal drag rate c (a_drag = -c v).
    d_hat : (3,) ndarray  [m/s^2], optional
        Estimated unknown acceleration (world frame).
    flat : bool
        True: the full flat sense, with the held vertical acceleration (1 + a_z / g). False: the hover
        sense of the paper, theta = b3_x / b3_z (+ drag and estimate terms), the (a_z / g) tan(tilt)
        effect being left to the disturbance set.
    """
    d = np.zeros(3) if d_hat is None else np.asarray(d_hat, float)
    b3 = vehicle.rotation[:, 2]
    bz = max(float(b3[2]), MIN_B3Z)
    p, v = np.asarray(vehicle.position), np.asarray(vehicle.velocity)
    lift = (g + a_z) if flat else g
    ax = lift * b3[0] / bz - drag_rate * v[0] + d[0]
    ay = lift * b3[1] / bz - drag_rate * v[1] + d[1]
    return {
        "x": np.array([p[0], v[0], ax / g]),
        "y": np.array([p[1], v[1], -ay / g]),
        "z": np.array([p[2], v[2]]),
    }


def flat_tilt_reference(ref: LandingReference) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The x and y axis references with the deck tilt mapped to flat tilt states (theta = n_x / n_z)."""
    rx, ry = np.array(ref.x, float), np.array(ref.y, float)
    n = np.array([axis_from_tilt(th, ph) for th, ph in zip(rx[:, 2], ry[:, 2])])
    rx[:, 2] = n[:, 0] / n[:, 2]
    ry[:, 2] = -n[:, 1] / n[:, 2]
    return rx, ry


def attitude_tilt_reference(
    ref: LandingReference,
    drag_rate: float = 0.0,
    d_hat: NDArray[np.float64] | None = None,
    g: float = GRAVITY,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The x and y axis references whose tilt states are those of a thrust axis along the deck normal.

    The tilt states of :func:`axis_states` carry the drag and the estimated acceleration,
    theta = b3_x / b3_z + (d_x - c v_x) / g and phi = -b3_y / b3_z - (d_y - c v_y) / g (hover sense; at
    the reference the vertical acceleration is 0, so the flat sense is the same). A reference built
    from the deck tilt alone (:func:`flat_tilt_reference`) asks, in a steady wind d, for a thrust axis
    tilted by about d / g from the deck normal at touchdown; this one asks for the normal itself.

    Parameters
    ----------
    ref : LandingReference
    drag_rate : float  [1/s]
        Known linear horizontal drag rate c, applied to the reference velocity.
    d_hat : (3,) ndarray  [m/s^2], optional
        Estimated unknown acceleration (world frame); None = no estimate.
    """
    rx, ry = flat_tilt_reference(ref)
    d = np.zeros(3) if d_hat is None else np.asarray(d_hat, float)
    rx[:, 2] += (d[0] - drag_rate * rx[:, 1]) / g
    ry[:, 2] -= (d[1] - drag_rate * ry[:, 1]) / g
    return rx, ry


def axis_inputs_to_command(
    u: NDArray[np.float64],
    x: Mapping[str, NDArray[np.float64]],
    vehicle: VehicleState,
    yaw_rate_cmd: float,
    mass: float,
    max_thrust: float,
    dt: float,
    rate_tau: float = 0.0,
    drag_rate: float = 0.0,
    drag_rate_z: float = 0.0,
    d_hat: NDArray[np.float64] | None = None,
    flat: bool = True,
    g: float = GRAVITY,
) -> Command:
    """Collective thrust and body rates from (theta_dot, phi_dot, a_z) (module docstring, step 3).

    Parameters
    ----------
    u : (3,) ndarray  [rad/s, rad/s, m/s^2]
        (theta_dot, phi_dot, a_z).
    x : mapping
        The axis states the inputs were computed for.
    vehicle : VehicleState
    yaw_rate_cmd : float  [rad/s]
        Desired Euler yaw rate.
    mass, max_thrust, dt : float  [kg], [N], [s]
    rate_tau : float  [s]
        Time constant of the vehicle's body-rate loop; > 0 adds a lead so the rotation over the period
        is the one planned despite the loop's lag (0: rates tracked instantly, as the paper assumes).
    drag_rate, drag_rate_z : float  [1/s]
        Known linear drag rates (horizontal, vertical) compensated by feed-forward.
    d_hat : (3,) ndarray  [m/s^2], optional
        Estimated unknown acceleration, compensated by feed-forward.
    flat : bool
        The tilt-state sense, as in :func:`axis_states`.
    """
    d = np.zeros(3) if d_hat is None else np.asarray(d_hat, float)
    theta_dot, phi_dot, a_z = (float(v) for v in u)
    R = vehicle.rotation
    b3 = R[:, 2]
    theta_end = float(x["x"][2]) + theta_dot * dt
    phi_end = float(x["y"][2]) + phi_dot * dt
    vel = np.asarray(vehicle.velocity, float)
    fz = max(g + a_z + drag_rate_z * vel[2] - d[2], 0.1 * g)
    f = np.array(
        [
            g * theta_end + drag_rate * vel[0] - d[0],
            -g * phi_end + drag_rate * vel[1] - d[1],
            fz if flat else g,
        ]
    )
    b3_end = f / np.linalg.norm(f)
    body = R.T @ (b3_end - b3)  # rotation needed over the period, as a small body-frame rotation
    delta = np.array([-body[1], body[0]])  # (p, q) integrated over dt
    if rate_tau > 0.0:
        # First-order rate loop w_dot = (w_cmd - w) / tau: over dt the rotation is
        # w_cmd dt + (w0 - w_cmd) tau a, a = 1 - exp(-dt / tau); solve for w_cmd (deadbeat lead).
        a = 1.0 - math.exp(-dt / rate_tau)
        w0 = np.asarray(vehicle.body_rates, float)[:2]
        p, q = (delta - w0 * rate_tau * a) / (dt - rate_tau * a)
    else:
        p, q = delta / dt
    e_phi, e_theta, _ = (float(a) for a in vehicle.euler)
    cos_phi = math.cos(e_phi)
    r = (yaw_rate_cmd * math.cos(e_theta) - math.sin(e_phi) * q) / (cos_phi if abs(cos_phi) > 1e-3 else 1e-3)
    thrust = mass * fz / max(float(b3[2]), MIN_B3Z)
    thrust = float(np.clip(thrust, 0.0, max_thrust))
    return Command(thrust=thrust, body_rates=np.array([p, q, r]), axis_inputs=np.array(u, float))
