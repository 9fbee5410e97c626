"""The UAV control architecture of Sec. IV (Fig. 4): three axis problems, one joint horizon, yaw PD.

Modules: :mod:`rvhmpc.control.axes` (the maps of steps 1 and 3), :mod:`rvhmpc.control.estimator`
(the disturbance estimate), :mod:`rvhmpc.control.controller` (:class:`UAVController`).

Per step:
1. the vehicle state is split into the axis states of eq. (11): x1 = (p_x, v_x, theta),
   x2 = (p_y, v_y, phi), x3 = (p_z, v_z). Eq. (11) says v_x_dot = g theta and v_y_dot = -g phi; with
   thrust T along the thrust axis b3 (third column of R) and T b3_z / m = g + a_z, the true horizontal
   acceleration is a_x = (g + a_z) b3_x / b3_z - c v_x (c: a known linear drag rate,
   ``control.drag_rate``). Two senses of the tilt states (``control.tilt_model``):
   - "hover" (default, the paper's): theta = b3_x / b3_z - c v_x / g, phi = -(b3_y / b3_z - c v_y / g);
     the a_z tan(tilt) term is left to the disturbance set, as the paper's remark on linearisation says;
   - "flat": theta = a_x / g, phi = -a_y / g, with a_z the vertical acceleration currently held; exact
     for the translational dynamics, but at low thrust it asks for large rotations that the rate limit
     can clip (3/8 RotorPy landings against 8/8 for "hover": docs/results/tilt-model).
   The drag term makes eq. (11) exact for the drag the controller knows (a feed-forward);
   Optionally (``control.disturbance_observer_tau`` > 0) an unknown, slowly varying acceleration d
   (steady wind, a payload, thrust-model error) is estimated from the velocity change over each period,
   d_k = (1 - alpha) d_{k-1} + alpha ((v_k - v_{k-1}) / dt - a_model), alpha = dt / tau, while the
   vehicle holds its hover before the landing (:meth:`UAVController.hold_command`), and folded in like
   the drag. It is frozen once the landing is enabled: a changing estimate would enter the tilt states
   as a disturbance far outside W during the ~2 s manoeuvre (an offset-free extension of ours; the
   paper leaves wind to W);
2. the robust VH-MPC (:class:`rvhmpc.mpc.RobustVHMPC`) solves every axis for every candidate N
   and picks N* = argmin gamma N + sum_i J_i (eq. 13). The reference tilt (the deck normal n) is
   mapped the same way: theta_ref = n_x / n_z, phi_ref = -n_y / n_z;
3. the axis inputs (theta_dot, phi_dot, a_z) become a collective thrust and body rates:
   - thrust T = m (g + a_z + c_z v_z) / b3_z, so the vertical acceleration is exactly a_z, clipped to
     [0, T_max];
   - the thrust axis that realises the tilt states at the end of the period,
     b3_end ~ [g theta_end + c v_x, -g phi_end + c v_y, g] ("hover"; g + a_z + c_z v_z for "flat") with
     theta_end = theta + theta_dot dt, is reached by
     rotating at b3_dot = (b3_end - b3) / dt (world frame); since b3_dot = R (omega x e3) =
     R [q, -p, 0]', the body rates are p = -(R' b3_dot)_y, q = (R' b3_dot)_x. At hover this is
     (p, q) = (phi_dot, theta_dot), as eq. (11) assumes;
   - yaw: a PD loop to the deck's yaw, psi_dot_cmd = psi_dot_deck + k_p wrap(psi_deck - psi)
     + k_d (psi_dot_deck - psi_dot), clipped; r is chosen so the Euler yaw rate equals psi_dot_cmd given
     p, q: psi_dot = (sin(phi) q + cos(phi) r) / cos(theta).
"""

from rvhmpc.control.axes import (
    attitude_tilt_reference,
    axis_inputs_to_command,
    axis_states,
    flat_tilt_reference,
)
from rvhmpc.control.controller import ControlOutput, UAVController
from rvhmpc.control.estimator import DisturbanceEstimator

__all__ = [
    "ControlOutput",
    "DisturbanceEstimator",
    "UAVController",
    "axis_inputs_to_command",
    "axis_states",
    "attitude_tilt_reference",
    "flat_tilt_reference",
]
