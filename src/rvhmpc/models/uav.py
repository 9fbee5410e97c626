"""The decoupled hover-linearised UAV model of eq. (11).

Frames: world z up. Attitude uses R = Rz(psi) Ry(theta) Rx(phi) (the paper's Euler XYZ, extrinsic),
for which the thrust axis at psi = 0 is b3 = [cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta)].
Linearising v_dot = -g e3 + (T/m) b3 at hover (T = m g, small angles) gives
v_x_dot = g theta, v_y_dot = -g phi and v_z_dot = T/m - g =: a_z. The angles are treated as integrators
of the tilt-rate inputs (theta_dot, phi_dot); ``rvhmpc.control`` maps them to body rates.

Axes (eq. 11a-c):
- "x": state (p_x [m], v_x [m/s], theta [rad]), input theta_dot [rad/s] (pitch rate);
- "y": state (p_y [m], v_y [m/s], phi [rad]),   input phi_dot [rad/s]   (roll rate);
- "z": state (p_z [m], v_z [m/s]),               input a_z [m/s^2]       (thrust acceleration).
"""

from __future__ import annotations

import numpy as np

from rvhmpc.constants import GRAVITY
from rvhmpc.models.lti import ContinuousLTI

__all__ = ["AXES", "GRAVITY", "STATE_NAMES", "INPUT_NAMES", "axis_model"]

AXES = ("x", "y", "z")
STATE_NAMES = {"x": ("p_x", "v_x", "theta"), "y": ("p_y", "v_y", "phi"), "z": ("p_z", "v_z")}
INPUT_NAMES = {"x": ("theta_dot",), "y": ("phi_dot",), "z": ("a_z",)}


def axis_model(axis: str, g: float = GRAVITY) -> ContinuousLTI:
    """Continuous-time model of one axis, eq. (11).

    Parameters
    ----------
    axis : {"x", "y", "z"}
    g : float  [m/s^2]
    """
    if axis == "x":
        A = [[0.0, 1.0, 0.0], [0.0, 0.0, g], [0.0, 0.0, 0.0]]
        B = [[0.0], [0.0], [1.0]]
    elif axis == "y":
        A = [[0.0, 1.0, 0.0], [0.0, 0.0, -g], [0.0, 0.0, 0.0]]
        B = [[0.0], [0.0], [1.0]]
    elif axis == "z":
        A = [[0.0, 1.0], [0.0, 0.0]]
        B = [[0.0], [1.0]]
    else:
        raise ValueError(f"axis: must be one of {AXES}, got {axis!r}")
    return ContinuousLTI(np.array(A), np.array(B))
