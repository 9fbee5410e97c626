"""Rotation conventions shared by every layer: Euler angles, body rates, tilt of a thrust axis.

Frames: world frame ENU-like (z up); body frame FLU (x forward, y left, z up). Attitude is the Euler triple
(phi, theta, psi) = (roll, pitch, yaw) with R = Rz(psi) @ Ry(theta) @ Rx(phi) mapping body vectors into
the world frame (``scipy.spatial.transform.Rotation.from_euler("xyz", [phi, theta, psi])``, extrinsic
x-y-z): the paper's "Euler XYZ", for which a positive pitch tilts the thrust towards +x and a positive
roll towards -y, as in eq. (11).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "AXIS_NORM_TOL",
    "axis_from_tilt",
    "body_rates_to_euler_rates",
    "euler_rates_to_body_rates",
    "euler_from_thrust_axis",
    "euler_to_matrix",
    "normal_rate",
    "tilt_from_axis",
]

AXIS_NORM_TOL = 1e-12
"""Axes shorter than this cannot be normalised in :func:`tilt_from_axis`."""


def euler_to_matrix(euler: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix R = Rz(psi) Ry(theta) Rx(phi).

    Parameters
    ----------
    euler : (3,) ndarray  [rad]
        (phi, theta, psi) = (roll, pitch, yaw).

    Returns
    -------
    (3, 3) ndarray
        Body-to-world rotation.
    """
    phi, theta, psi = (float(a) for a in euler)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def euler_rates_to_body_rates(euler: ArrayLike, euler_rates: ArrayLike) -> NDArray[np.float64]:
    """Body angular velocity from Euler angles and their rates (exact, for R = Rz Ry Rx).

    With ``R = Rz(psi) Ry(theta) Rx(phi)`` the body-frame angular velocity is

    .. math::
        p = \\dot\\phi - \\sin\\theta\\,\\dot\\psi, \\quad
        q = \\cos\\phi\\,\\dot\\theta + \\sin\\phi\\cos\\theta\\,\\dot\\psi, \\quad
        r = -\\sin\\phi\\,\\dot\\theta + \\cos\\phi\\cos\\theta\\,\\dot\\psi.

    Parameters
    ----------
    euler : (3,) array_like  [rad]
        (phi, theta, psi).
    euler_rates : (3,) array_like  [rad/s]
        (phi_dot, theta_dot, psi_dot).

    Returns
    -------
    (3,) ndarray  [rad/s]
        (p, q, r) in the body frame (FLU).
    """
    phi, theta, _ = (float(a) for a in np.asarray(euler, dtype=float).reshape(3))
    dphi, dtheta, dpsi = (float(a) for a in np.asarray(euler_rates, dtype=float).reshape(3))
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return np.array(
        [
            dphi - st * dpsi,
            cf * dtheta + sf * ct * dpsi,
            -sf * dtheta + cf * ct * dpsi,
        ]
    )


def body_rates_to_euler_rates(euler: ArrayLike, body_rates: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`euler_rates_to_body_rates` (singular at theta = +-pi/2).

    Parameters
    ----------
    euler : (3,) array_like  [rad]
        (phi, theta, psi).
    body_rates : (3,) array_like  [rad/s]
        (p, q, r).

    Returns
    -------
    (3,) ndarray  [rad/s]
        (phi_dot, theta_dot, psi_dot).

    Raises
    ------
    ValueError
        At the gimbal-lock singularity ``cos(theta) = 0``.
    """
    phi, theta, _ = (float(a) for a in np.asarray(euler, dtype=float).reshape(3))
    p, q, r = (float(a) for a in np.asarray(body_rates, dtype=float).reshape(3))
    sf, cf = math.sin(phi), math.cos(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    if abs(ct) < 1e-9:
        raise ValueError("body_rates_to_euler_rates: pitch at +-90 deg (gimbal lock)")
    return np.array(
        [
            p + sf * tt * q + cf * tt * r,
            cf * q - sf * r,
            (sf * q + cf * r) / ct,
        ]
    )


def axis_from_tilt(theta: float, phi: float) -> NDArray[np.float64]:
    """Thrust axis b_3 of the yaw-free tilt (theta, phi): the third column of Ry(theta) Rx(phi).

    Parameters
    ----------
    theta : float  [rad]
        Pitch (tilts b_3 towards +x).
    phi : float  [rad]
        Roll (tilts b_3 towards -y).

    Returns
    -------
    (3,) ndarray  [-]
        Unit vector [cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta)].
    """
    cf = math.cos(phi)
    return np.array([cf * math.sin(theta), -math.sin(phi), cf * math.cos(theta)])


def tilt_from_axis(b3: ArrayLike) -> tuple[float, float]:
    """Yaw-free tilt (theta, phi) whose thrust axis is ``b3`` (inverse of :func:`axis_from_tilt`).

    Parameters
    ----------
    b3 : (3,) array_like  [-]
        Axis direction (normalised internally).

    Returns
    -------
    theta : float  [rad]
        atan2(n_x, n_z), in (-pi, pi].
    phi : float  [rad]
        asin(-n_y), in [-pi/2, pi/2].

    Raises
    ------
    ValueError
        Wrong shape, non-finite or (near-)zero axis.
    """
    n = np.asarray(b3, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)):
        raise ValueError(f"b3: expected a finite (3,) vector, got {n!r}")
    norm = float(np.linalg.norm(n))
    if norm < AXIS_NORM_TOL:
        raise ValueError("b3: zero-length axis has no tilt")
    n = n / norm
    theta = math.atan2(n[0], n[2])
    phi = math.asin(float(np.clip(-n[1], -1.0, 1.0)))
    return theta, phi


def normal_rate(euler: ArrayLike, euler_rate: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of the deck normal n = Rz(psi) [cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta)].

    Parameters
    ----------
    euler : (3,) array_like  [rad]
        (roll, pitch, yaw).
    euler_rate : (3,) array_like  [rad/s]

    Returns
    -------
    (3,) ndarray  [1/s]
    """
    phi, theta, psi = (float(a) for a in euler)
    dphi, dtheta, dpsi = (float(a) for a in euler_rate)
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    b = np.array([cf * st, -sf, cf * ct])
    db = np.array([-sf * st, -cf, -sf * ct]) * dphi + np.array([cf * ct, 0.0, -cf * st]) * dtheta
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    drz = np.array([[-sp, -cp, 0.0], [cp, -sp, 0.0], [0.0, 0.0, 0.0]]) * dpsi
    return rz @ db + drz @ b


def euler_from_thrust_axis(b3: ArrayLike, psi: float) -> tuple[float, float, float]:
    """Euler angles (roll, pitch, yaw) of the attitude with thrust axis ``b3`` (world) and heading ``psi``.

    With R = Rz(psi) Ry(theta) Rx(phi), the thrust axis seen in the yawed frame, Rz(-psi) b3, has the
    yaw-free tilt of :func:`tilt_from_axis`: theta = atan2(b_x, b_z), phi = asin(-b_y).

    Parameters
    ----------
    b3 : (3,) array_like  [-]
        Thrust axis direction (normalised internally).
    psi : float  [rad]
    """
    b = np.asarray(b3, dtype=float)
    b = b / np.linalg.norm(b)
    c, s_ = math.cos(psi), math.sin(psi)
    bx, by = c * b[0] + s_ * b[1], -s_ * b[0] + c * b[1]  # Rz(-psi) b3
    pitch = math.atan2(bx, b[2])
    roll = math.asin(float(np.clip(-by, -1.0, 1.0)))
    return roll, pitch, float(psi)
