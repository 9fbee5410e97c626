"""The UAV control architecture of Sec. IV (Fig. 4): three axis problems, one joint horizon, yaw PD.

Per step:
1. the vehicle state is split into the axis states of eq. (11): x1 = (p_x, v_x, theta),
   x2 = (p_y, v_y, phi), x3 = (p_z, v_z), where (theta, phi) is the *yaw-free tilt* of the thrust axis
   b3 (the third column of R): theta = atan2(b3_x, b3_z), phi = asin(-b3_y). At psi = 0 these are the
   Euler pitch and roll; for any yaw they are the world-frame tilts the decoupled model of eq. (11)
   describes;
2. the robust VH-MPC (:class:`rvhmpc.mpc.vhmpc.RobustVHMPC`) solves every axis for every candidate N
   and picks N* = argmin gamma N + sum_i J_i (eq. 13);
3. the axis inputs (theta_dot, phi_dot, a_z) become a collective thrust and body rates:
   - thrust T = m (g + a_z) / b3_z, so the vertical acceleration is exactly a_z (tilt compensation),
     clipped to [0, T_max];
   - the commanded tilt rates give the world-frame rate of the thrust axis,
     b3_dot = (d b3 / d theta) theta_dot + (d b3 / d phi) phi_dot; since b3_dot = R (omega x e3) =
     R [q, -p, 0]', the body rates are p = -(R' b3_dot)_y and q = (R' b3_dot)_x. At hover this is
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
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepResult
from rvhmpc.platform.reference import LandingReference, tilt_from_axis
from rvhmpc.platform.state import DeckState
from rvhmpc.plants.base import Command, VehicleState, body_rates_to_euler_rates
from rvhmpc.tube.design import AxisTube

__all__ = ["ControlOutput", "UAVController", "axis_states", "axis_inputs_to_command"]


def axis_states(vehicle: VehicleState) -> dict[str, NDArray[np.float64]]:
    """The axis states of eq. (11) from the full vehicle state (yaw-free tilt, see module docstring)."""
    theta, phi = tilt_from_axis(vehicle.rotation[:, 2])
    p, v = np.asarray(vehicle.position), np.asarray(vehicle.velocity)
    return {
        "x": np.array([p[0], v[0], theta]),
        "y": np.array([p[1], v[1], phi]),
        "z": np.array([p[2], v[2]]),
    }


def axis_inputs_to_command(
    u: NDArray[np.float64],
    vehicle: VehicleState,
    yaw_rate_cmd: float,
    mass: float,
    max_thrust: float,
    g: float = GRAVITY,
) -> Command:
    """Collective thrust and body rates from (theta_dot, phi_dot, a_z) (see module docstring, step 3).

    Parameters
    ----------
    u : (3,) ndarray  [rad/s, rad/s, m/s^2]
        (theta_dot, phi_dot, a_z).
    vehicle : VehicleState
    yaw_rate_cmd : float  [rad/s]
        Desired Euler yaw rate.
    mass, max_thrust : float  [kg], [N]
    """
    theta_dot, phi_dot, a_z = (float(v) for v in u)
    R = vehicle.rotation
    b3 = R[:, 2]
    theta, phi = tilt_from_axis(b3)
    ct, st, cf, sf = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    db3 = np.array([cf * ct, 0.0, -cf * st]) * theta_dot + np.array([-sf * st, -cf, -sf * ct]) * phi_dot
    body = R.T @ db3
    p, q = -body[1], body[0]
    e_phi, e_theta, _ = (float(a) for a in vehicle.euler)
    cos_phi = math.cos(e_phi)
    r = (yaw_rate_cmd * math.cos(e_theta) - math.sin(e_phi) * q) / (cos_phi if abs(cos_phi) > 1e-3 else 1e-3)
    thrust = mass * (g + a_z) / max(float(b3[2]), 0.2)
    thrust = float(np.clip(thrust, 0.0, max_thrust))
    return Command(thrust=thrust, body_rates=np.array([p, q, r]), axis_inputs=np.array(u, float))


@dataclass(frozen=True)
class ControlOutput:
    """One step of the UAV controller: the command and the MPC step behind it."""

    command: Command
    mpc: StepResult
    x: dict[str, NDArray[np.float64]]
    yaw_rate_cmd: float


class UAVController:
    """Robust VH-MPC on the three decoupled axes, joint horizon, yaw PD (Fig. 4).

    Parameters
    ----------
    cfg : Config
        Table I parameters (``cfg.mpc``), vehicle (``cfg.vehicle``).
    tubes : mapping of str -> AxisTube
        The certified tubes of the axes "x", "y", "z".
    """

    def __init__(self, cfg: Config, tubes: Mapping[str, AxisTube]) -> None:
        self.cfg = cfg
        self.tubes = dict(tubes)
        qps: dict[str, AxisQP] = {a: t.to_axis_qp(cfg.mpc.N_max) for a, t in self.tubes.items()}
        dN = None if cfg.mpc.dN < 0 else cfg.mpc.dN
        self.mpc = RobustVHMPC(
            qps, gamma=cfg.mpc.gamma, dN=dN, solver=cfg.mpc.solver, u_max={a: t.u_max for a, t in self.tubes.items()}
        )

    def reset(self) -> None:
        self.mpc.reset()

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

    def step(self, vehicle: VehicleState, ref: LandingReference, deck_now: DeckState) -> ControlOutput:
        """Compute the command for the current vehicle state and landing reference."""
        x = axis_states(vehicle)
        res = self.mpc.step(x, {"x": ref.x, "y": ref.y, "z": ref.z})
        u = np.array([res.u["x"][0], res.u["y"][0], res.u["z"][0]])
        yaw_cmd = self.yaw_rate(vehicle, float(deck_now.euler[2]), float(deck_now.euler_rate[2]))
        cmd = axis_inputs_to_command(u, vehicle, yaw_cmd, self.cfg.vehicle.mass, self.cfg.vehicle.max_thrust)
        return ControlOutput(command=cmd, mpc=res, x=x, yaw_rate_cmd=yaw_cmd)
