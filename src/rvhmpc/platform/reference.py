"""Landing reference r(k + j), j = 0..N, of the decoupled axis models (paper Sections IV-V).

The paper uses the predicted platform state as the reference of the per-axis problems (6) and, in the
experiments (Section V-D), adds "a downward landing velocity of v_z,land, normal to the platform" so
that the touchdown is timely and decisive. For each predicted deck state (position p_d, velocity v_d,
Euler angles eta_d, normal n = R(eta_d) e_3) this module builds

* position  p_ref = p_d + h_gear n         (the centre of mass sits h_gear above the deck along n);
* velocity  v_ref = v_d + v_z,land n       (v_z,land < 0: towards the deck along its normal);
* tilt      (theta_ref, phi_ref) = tilt_from_axis(n): the thrust axis b_3 of the vehicle is aligned
  with the deck normal at touchdown;
* yaw       psi_ref = psi_d (the deck yaw, unwrapped along the horizon, for the separate yaw loop).

Yaw-free tilt angles
--------------------
The linear axis models (eq. 9) describe the attitude by pitch theta (x axis) and roll phi (y axis) at
zero yaw. With R = Rz(0) Ry(theta) Rx(phi) the thrust direction is

    b_3 = [cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta)],

so a unit axis n maps to theta = atan2(n_x, n_z), phi = asin(-n_y) (:func:`tilt_from_axis`, inverse
:func:`axis_from_tilt`). A deck pitched by +20 deg (about y) gives theta_ref = +20 deg; a deck rolled
by +15 deg gives phi_ref = +15 deg; a yawed deck gives the tilt of its normal in world axes.
"""

from __future__ import annotations

import logging
import math
from typing import Sequence

import numpy as np

from rvhmpc.platform.deck import sample_states
from rvhmpc.platform.state import DeckMotion
from rvhmpc.rotations import axis_from_tilt, normal_rate, tilt_from_axis
from rvhmpc.types import DeckState, LandingReference

__all__ = [
    "LandingReference",
    "axis_from_tilt",
    "descent_slope",
    "landing_reference",
    "normal_rate",
    "reference_from_deck",
    "tilt_from_axis",
]

logger = logging.getLogger(__name__)

TIME_STEP_TOL = 1e-12
"""Predicted deck states must have strictly increasing times by more than this [s]."""


def landing_reference(
    predicted: Sequence[DeckState],
    v_z_land: float,
    h_gear: float,
    *,
    include_rotation: bool = False,
) -> LandingReference:
    """Landing reference from predicted deck states (the r(k + j) of eqs. (5) and (10)).

    Parameters
    ----------
    predicted : sequence of DeckState, length N+1
        Deck states at t_k, t_k + dt, ... (e.g. :meth:`DeckEKF.predict` or :func:`sample_states`);
        strictly increasing times.
    v_z_land : float  [m/s]
        Landing speed along the deck normal, <= 0 (``mpc.v_z_land``; Table I: -0.35 m/s).
    h_gear : float  [m]
        Distance from the vehicle's centre of mass to the deck plane at touchdown, along the normal,
        >= 0 (``vehicle.gear_height``; 0: the reference is the deck point itself, as in the paper).
    include_rotation : bool
        If True, add the lever-arm term h_gear dn/dt to the reference velocity so that it is the exact
        derivative of the reference position minus the landing speed (default False, the paper's
        v_d + v_z,land n; the term is at most h_gear * |eta_dot|).

    Returns
    -------
    LandingReference

    Raises
    ------
    ValueError
        Empty or non-increasing ``predicted``, non-finite states, v_z_land > 0 or h_gear < 0.
    """
    states = list(predicted)
    if not states:
        raise ValueError("predicted: needs at least one DeckState")
    if not (math.isfinite(v_z_land) and v_z_land <= 0.0):
        raise ValueError(f"v_z_land: must be finite and <= 0 (towards the deck), got {v_z_land!r}")
    if not (math.isfinite(h_gear) and h_gear >= 0.0):
        raise ValueError(f"h_gear: must be finite and >= 0, got {h_gear!r}")
    t = np.array([s.t for s in states], dtype=float)
    if t.size > 1 and np.any(np.diff(t) <= TIME_STEP_TOL):
        raise ValueError("predicted: state times must be strictly increasing")
    pos = np.array([s.position for s in states], dtype=float)
    vel = np.array([s.velocity for s in states], dtype=float)
    eul = np.array([s.euler for s in states], dtype=float)
    rate = np.array([s.euler_rate for s in states], dtype=float)
    for name, arr in (("position", pos), ("velocity", vel), ("euler", eul), ("euler_rate", rate)):
        if arr.shape != (t.size, 3) or not np.all(np.isfinite(arr)):
            raise ValueError(f"predicted: every DeckState.{name} must be a finite (3,) vector")

    normal = np.array([s.normal for s in states])
    p_ref = pos + h_gear * normal
    v_ref = vel + v_z_land * normal
    if include_rotation and h_gear > 0.0:
        v_ref = v_ref + h_gear * np.array([normal_rate(e, r) for e, r in zip(eul, rate)])
    tilt = np.array([tilt_from_axis(n) for n in normal])  # (N+1, 2): theta, phi
    yaw = np.unwrap(eul[:, 2])
    logger.debug("landing reference over %d samples, v_z_land=%.3g, h_gear=%.3g", t.size, v_z_land, h_gear)
    return LandingReference(
        t=t,
        x=np.column_stack([p_ref[:, 0], v_ref[:, 0], tilt[:, 0]]),
        y=np.column_stack([p_ref[:, 1], v_ref[:, 1], tilt[:, 1]]),
        z=np.column_stack([p_ref[:, 2], v_ref[:, 2]]),
        yaw=yaw,
        yaw_rate=rate[:, 2].copy(),
        normal=normal,
        v_z_land=float(v_z_land),
        h_gear=float(h_gear),
    )


def reference_from_deck(
    deck: DeckMotion,
    t0: float,
    dt: float,
    N_max: int,
    v_z_land: float,
    h_gear: float,
    *,
    include_rotation: bool = False,
) -> LandingReference:
    """Landing reference from the true deck motion (ideal-prediction mode, tests).

    Parameters
    ----------
    deck : DeckMotion
    t0 : float  [s]
        Time of sample j = 0.
    dt : float  [s]
        Sample spacing (the control period ``mpc.dt``).
    N_max : int
        Longest horizon (``mpc.N_max``); the reference has N_max + 1 samples.
    v_z_land, h_gear, include_rotation
        As in :func:`landing_reference`.

    Returns
    -------
    LandingReference
    """
    return landing_reference(
        sample_states(deck, t0, dt, N_max),
        v_z_land=v_z_land,
        h_gear=h_gear,
        include_rotation=include_rotation,
    )


def descent_slope(ref: LandingReference, dt: float) -> dict[str, np.ndarray]:
    """Per-axis slope s_j of the time-to-go reference offset r^N_j = r_j + (N - j) s_j (eq. 6).

    s_j = |v_z,land| dt n_j on the position components: the reference of a plan with N - j steps to go
    sits (N - j) dt |v_z,land| above the deck along its normal n_j, so every candidate plan approaches
    the deck along the normal at the landing speed and reaches it only at its final step (the terminal
    target r_N is unchanged). The offset is consistent with the reference velocity v_d + v_z,land n, which
    already says "closing along n at |v_z,land|"; without it, the position reference sits on the deck for
    the whole horizon and the plan descends to gear height early, so a tilted or heaving deck meets a foot
    before the plan ends. Only the cost changes, not the constraints or the terminal equality: Proposition
    1 is untouched.

    Parameters
    ----------
    ref : LandingReference
    dt : float  [s]
        Control period.

    Returns
    -------
    dict of str -> ndarray
        "x": (N+1, 3), "y": (N+1, 3), "z": (N+1, 2) slopes in the axis-state units.
    """
    c = abs(ref.v_z_land) * dt
    n = ref.normal
    zeros = np.zeros(len(n))
    return {
        "x": np.column_stack([c * n[:, 0], zeros, zeros]),
        "y": np.column_stack([c * n[:, 1], zeros, zeros]),
        "z": np.column_stack([c * n[:, 2], zeros]),
    }
