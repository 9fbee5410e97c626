"""The UAV control architecture of Sec. IV (Fig. 4): three axis problems, one joint horizon, yaw PD.

Per step:
1. the vehicle state is split into the axis states of eq. (11): x1 = (p_x, v_x, theta),
   x2 = (p_y, v_y, phi), x3 = (p_z, v_z). Eq. (11) says v_x_dot = g theta and v_y_dot = -g phi; with
   thrust T along the thrust axis b3 (third column of R) and T b3_z / m = g + a_z, the true horizontal
   acceleration is a_x = (g + a_z) b3_x / b3_z - c v_x (c: a known linear drag rate,
   ``vehicle.drag_rate``). Two senses of the tilt states (``vehicle.tilt_model``):
   - "hover" (default, the paper's): theta = b3_x / b3_z - c v_x / g, phi = -(b3_y / b3_z - c v_y / g);
     the a_z tan(tilt) term is left to the disturbance set, as the paper's remark on linearisation says;
   - "flat": theta = a_x / g, phi = -a_y / g, with a_z the vertical acceleration currently held; exact
     for the translational dynamics, but at low thrust it asks for large rotations that the rate limit
     can clip (in our RotorPy campaign 18/20 landings against 20/20 for "hover").
   The drag term makes eq. (11) exact for the drag the controller knows (a feed-forward);
   Optionally (``vehicle.disturbance_observer_tau`` > 0) an unknown, slowly varying acceleration d
   (steady wind, a payload, thrust-model error) is estimated from the velocity change over each period,
   d_k = (1 - alpha) d_{k-1} + alpha ((v_k - v_{k-1}) / dt - a_model), alpha = dt / tau, while the
   vehicle holds its hover before the landing (:meth:`UAVController.hover_command`), and folded in like
   the drag. It is frozen once the landing is enabled: a changing estimate would enter the tilt states
   as a disturbance far outside W during the ~2 s manoeuvre (an offset-free extension of ours; the
   paper leaves wind to W);
2. the robust VH-MPC (:class:`rvhmpc.mpc.vhmpc.RobustVHMPC`) solves every axis for every candidate N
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

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.models import GRAVITY
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepResult
from rvhmpc.platform.reference import LandingReference, axis_from_tilt
from rvhmpc.platform.state import DeckState
from rvhmpc.plants.base import Command, VehicleState, body_rates_to_euler_rates
from rvhmpc.tube.design import AxisTube

__all__ = ["ControlOutput", "UAVController", "axis_inputs_to_command", "axis_states", "flat_tilt_reference"]

#: Smallest thrust-axis z component used in divisions (tilts beyond ~78 deg are clamped).
MIN_B3Z = 0.2
#: Bound on each component of the disturbance estimate [m/s^2].
D_HAT_MAX = 3.0
#: Hover-hold gains (position [1/s^2], velocity [1/s]) and tilt time constant [s].
HOVER_KP, HOVER_KD, HOVER_TILT_TAU = 2.0, 2.5, 0.15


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
    f = np.array([g * theta_end + drag_rate * vel[0] - d[0], -g * phi_end + drag_rate * vel[1] - d[1], fz if flat else g])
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


@dataclass(frozen=True)
class ControlOutput:
    """One step of the UAV controller: the command and the MPC step behind it."""

    command: Command
    mpc: StepResult
    x: dict[str, NDArray[np.float64]]
    yaw_rate_cmd: float
    ref: dict[str, NDArray[np.float64]]
    """The per-axis references given to the MPC (flat tilt states)."""


class UAVController:
    """Robust VH-MPC on the three decoupled axes, joint horizon, yaw PD (Fig. 4).

    Parameters
    ----------
    cfg : Config
        Table I parameters (``cfg.mpc``), vehicle (``cfg.vehicle``).
    tubes : mapping of str -> AxisTube
        The certified tubes of the axes "x", "y", "z".
    """

    def __init__(self, cfg: Config, tubes: Mapping[str, AxisTube], rate_tau: float | None = None) -> None:
        self.cfg = cfg
        self.rate_tau = cfg.vehicle.rate_time_constant if rate_tau is None else float(rate_tau)
        self.flat = cfg.vehicle.tilt_model == "flat"
        self.tubes = dict(tubes)
        self.mpc = RobustVHMPC.from_tubes(self.tubes, cfg.mpc)

        self.reset()

    def reset(self) -> None:
        """Forget the previous horizon, plan, commanded acceleration and disturbance estimate."""
        self.mpc.reset()
        self._a_z = 0.0
        self.d_hat = np.zeros(3)
        self._prev: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def _observe(self, vehicle: VehicleState) -> None:
        """Update the disturbance estimate d_hat from the last period (module docstring, step 1)."""
        v = self.cfg.vehicle
        tau = v.disturbance_observer_tau
        vel = np.asarray(vehicle.velocity, float)
        thrust_acc = self._thrust_acc(vehicle)
        if tau > 0 and self._prev is not None:
            vel_prev, acc_prev = self._prev
            dt = self.cfg.mpc.dt
            drag = np.array([v.drag_rate, v.drag_rate, v.drag_rate_z]) * 0.5 * (vel + vel_prev)
            a_model = 0.5 * (thrust_acc + acc_prev) - drag - np.array([0.0, 0.0, GRAVITY])
            alpha = min(1.0, dt / tau)
            resid = (vel - vel_prev) / dt - a_model
            self.d_hat = np.clip((1 - alpha) * self.d_hat + alpha * resid, -D_HAT_MAX, D_HAT_MAX)
        self._prev = (vel, thrust_acc)

    def _thrust_acc(self, vehicle: VehicleState) -> NDArray[np.float64]:
        """World-frame acceleration of the thrust currently held, T b3 / m with T b3_z / m = g + a_z."""
        b3 = vehicle.rotation[:, 2]
        return (GRAVITY + self._a_z) * b3 / max(float(b3[2]), MIN_B3Z)

    def hover_command(self, vehicle: VehicleState, p_hold: NDArray[np.float64], yaw: float) -> Command:
        """Position hold before the landing starts (a PD law through the same command mapping).

        The vehicle hovers where the landing is enabled, as in the paper's experiments; meanwhile the
        disturbance estimate converges. u = (theta_dot, phi_dot, a_z) with a_des = -k_p e - k_d v,
        the tilt states driven to a_des / g with time constant ``HOVER_TILT_TAU``.
        """
        v = self.cfg.vehicle
        self._observe(vehicle)
        x = axis_states(vehicle, self._a_z, v.drag_rate, self.d_hat, self.flat)
        e = np.asarray(vehicle.position, float) - np.asarray(p_hold, float)
        vel = np.asarray(vehicle.velocity, float)
        a_des = -HOVER_KP * e - HOVER_KD * vel
        theta_dot = (a_des[0] / GRAVITY - x["x"][2]) / HOVER_TILT_TAU
        phi_dot = (-a_des[1] / GRAVITY - x["y"][2]) / HOVER_TILT_TAU
        u = np.array(
            [
                np.clip(theta_dot, -self.tubes["x"].u_max[0], self.tubes["x"].u_max[0]),
                np.clip(phi_dot, -self.tubes["y"].u_max[0], self.tubes["y"].u_max[0]),
                np.clip(a_des[2], -self.tubes["z"].u_max[0], self.tubes["z"].u_max[0]),
            ]
        )
        yaw_cmd = self.yaw_rate(vehicle, yaw, 0.0)
        cmd = axis_inputs_to_command(
            u, x, vehicle, yaw_cmd, v.mass, v.max_thrust, self.cfg.mpc.dt, self.rate_tau, v.drag_rate,
            v.drag_rate_z, self.d_hat, self.flat,
        )
        self._a_z = float(u[2])
        return cmd

    def yaw_rate(self, vehicle: VehicleState, deck_yaw: float, deck_yaw_rate: float) -> float:
        """Yaw PD to the deck's yaw, with the deck's yaw rate as feed-forward (clipped)."""
        v = self.cfg.vehicle
        psi = float(vehicle.euler[2])
        err = (deck_yaw - psi + math.pi) % (2 * math.pi) - math.pi
        try:
            psi_dot = float(body_rates_to_euler_rates(vehicle.euler, vehicle.body_rates)[2])
        except ValueError:
            psi_dot = 0.0
        cmd = deck_yaw_rate + v.yaw_kp * err + v.yaw_kd * (deck_yaw_rate - psi_dot)
        return float(np.clip(cmd, -v.max_yaw_rate, v.max_yaw_rate))

    def step(
        self,
        vehicle: VehicleState,
        ref: LandingReference,
        deck_now: DeckState,
        x: Mapping[str, NDArray[np.float64]] | None = None,
    ) -> ControlOutput:
        """Compute the command for the current vehicle state and landing reference.

        Parameters
        ----------
        vehicle : VehicleState
        ref : LandingReference
            r(k + j), j = 0..N_max, with the deck tilt as Euler-like angles.
        deck_now : DeckState
            Current deck estimate (for the yaw loop).
        x : mapping, optional
            Axis states to use instead of :func:`axis_states` (the linear plant's exact states).
        """
        v = self.cfg.vehicle
        if x is None:
            x = axis_states(vehicle, self._a_z, v.drag_rate, self.d_hat, self.flat)  # d_hat frozen while landing
        else:
            x = dict(x)
        rx, ry = flat_tilt_reference(ref)
        res = self.mpc.step(x, {"x": rx, "y": ry, "z": ref.z})
        u = np.array([res.u["x"][0], res.u["y"][0], res.u["z"][0]])
        yaw_cmd = self.yaw_rate(vehicle, float(deck_now.euler[2]), float(deck_now.euler_rate[2]))
        cmd = axis_inputs_to_command(
            u, x, vehicle, yaw_cmd, v.mass, v.max_thrust, self.cfg.mpc.dt, self.rate_tau, v.drag_rate, v.drag_rate_z,
            self.d_hat, self.flat,
        )
        self._a_z = float(u[2])
        return ControlOutput(command=cmd, mpc=res, x=x, yaw_rate_cmd=yaw_cmd, ref={"x": rx, "y": ry, "z": ref.z})
