"""The UAV controller of Sec. IV (Fig. 4): robust VH-MPC on three axes, one joint horizon, yaw PD.

See :mod:`rvhmpc.control` for the architecture. :class:`UAVController` is built from a :class:`Config`
(``UAVController.from_config(cfg)``); :meth:`UAVController.step` maps a vehicle state and a landing
reference to a command, :meth:`UAVController.hold_command` holds a position (before the landing is
enabled, or while approaching).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.constants import GRAVITY
from rvhmpc.control.axes import (
    MIN_B3Z,
    attitude_tilt_reference,
    axis_inputs_to_command,
    axis_states,
    flat_tilt_reference,
)
from rvhmpc.control.estimator import DisturbanceEstimator
from rvhmpc.control.thrust_estimator import ThrustEstimator
from rvhmpc.mpc.types import AxisQP, HorizonSolver
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepResult
from rvhmpc.rotations import body_rates_to_euler_rates
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import Command, LandingReference, VehicleState

__all__ = ["ControlOutput", "UAVController"]


@dataclass(frozen=True)
class ControlOutput:
    """One step of the UAV controller: the command and the MPC step behind it.

    Attributes
    ----------
    command : Command
    mpc : StepResult
    x : dict of str -> ndarray
        The axis states the step used (eq. 11).
    yaw_rate_cmd : float  [rad/s]
    ref : dict of str -> ndarray
        The per-axis references given to the MPC (tilt states in the controller's sense).
    d_hat : (3,) ndarray  [m/s^2]
        The disturbance estimate folded into the step.
    """

    command: Command
    mpc: StepResult
    x: dict[str, NDArray[np.float64]]
    yaw_rate_cmd: float
    ref: dict[str, NDArray[np.float64]]
    d_hat: NDArray[np.float64]


class UAVController:
    """Robust VH-MPC on the three decoupled axes, joint horizon, yaw PD (Fig. 4).

    Parameters
    ----------
    cfg : Config
        Table I (``cfg.mpc``), the vehicle (``cfg.vehicle``: mass, thrust limit) and the controller's
        settings (``cfg.control``).
    tubes : mapping of str -> AxisTube
        The certified tubes of the axes "x", "y", "z".

    Examples
    --------
    >>> from rvhmpc import load_config, UAVController
    >>> ctl = UAVController.from_config(load_config())   # doctest: +SKIP
    """

    def __init__(self, cfg: Config, tubes: Mapping[str, AxisTube]) -> None:
        self.cfg = cfg
        self.tubes = dict(tubes)
        self.flat = cfg.control.tilt_model == "flat"
        self.mpc = RobustVHMPC.from_tubes(self.tubes, cfg.mpc)
        self.estimator = DisturbanceEstimator.from_config(cfg)
        self.thrust = ThrustEstimator.from_config(cfg)
        self._u_max = np.array([self.tubes[a].u_max[0] for a in ("x", "y", "z")])
        self.reset()

    @classmethod
    def from_config(cls, cfg: Config, tubes: Mapping[str, AxisTube] | None = None) -> UAVController:
        """The controller of ``cfg``; ``tubes`` default to :func:`rvhmpc.tube.cached_tubes` of ``cfg``."""
        if tubes is None:
            from rvhmpc.tube import cached_tubes

            tubes = cached_tubes(cfg)
        return cls(cfg, tubes)

    @property
    def d_hat(self) -> NDArray[np.float64]:
        """(3,) current disturbance estimate [m/s^2] (world frame)."""
        return self.estimator.d_hat

    def use_solver(self, solver: str | Callable[[AxisQP], HorizonSolver]) -> None:
        """Solve each horizon's QP with ``solver`` (a name of ``mpc.solver`` or a factory of a
        :class:`~rvhmpc.mpc.HorizonSolver` per axis QP, e.g. a faulty one), keeping everything else of
        ``[mpc]`` (gamma, dN, the input bounds, ``deadline_ms``, the QPs with their weights)."""
        m = self.mpc
        self.mpc = RobustVHMPC(
            m.qps, gamma=m.gamma, dN=m.dN, solver=solver, u_max=m.u_max, deadline_ms=m.deadline_ms
        )

    def reset(self) -> None:
        """Forget the previous horizon, plan, commanded acceleration and disturbance estimate."""
        self.mpc.reset()
        self.estimator.reset()
        self.thrust.reset()
        self._a_z = 0.0
        self._thrust_cmd = self.cfg.vehicle.hover_thrust
        self.last_axis_states: dict[str, NDArray[np.float64]] = {}

    @property
    def thrust_gain(self) -> float:
        """Current thrust-gain estimate k [-] (1 = the model; :mod:`rvhmpc.control.thrust_estimator`)."""
        return self.thrust.gain

    def _thrust_acc(self, vehicle: VehicleState) -> NDArray[np.float64]:
        """World-frame acceleration of the thrust currently held, T b3 / m with T b3_z / m = g + a_z
        (with the thrust-gain estimate: k T_cmd b3 / m, the thrust commanded)."""
        b3 = vehicle.rotation[:, 2]
        if self.thrust.enabled:
            return self.thrust.gain * self._thrust_cmd * b3 / self.cfg.vehicle.mass
        return (GRAVITY + self._a_z) * b3 / max(float(b3[2]), MIN_B3Z)

    def axis_states(self, vehicle: VehicleState) -> dict[str, NDArray[np.float64]]:
        """The axis states of eq. (11) of ``vehicle`` (tilt model, known drag and estimate folded in)."""
        return axis_states(vehicle, self._a_z, self.cfg.control.drag_rate, self.d_hat, self.flat)

    def _command(
        self,
        u: NDArray[np.float64],
        x: Mapping[str, NDArray[np.float64]],
        vehicle: VehicleState,
        yaw_cmd: float,
    ) -> Command:
        c, v = self.cfg.control, self.cfg.vehicle
        cmd = axis_inputs_to_command(
            u,
            x,
            vehicle,
            yaw_cmd,
            v.mass / self.thrust.gain,
            v.max_thrust,
            self.cfg.mpc.dt,
            c.rate_time_constant,
            c.drag_rate,
            c.drag_rate_z,
            self.d_hat,
            self.flat,
        )
        self._a_z = float(u[2])
        self._thrust_cmd = cmd.thrust
        return cmd

    def update_estimate(self, vehicle: VehicleState) -> NDArray[np.float64]:
        """One period's update of the disturbance estimate from ``vehicle`` (call once per control step,
        before the command is computed); returns the estimate [m/s^2]. The thrust-gain estimate, if on,
        is updated first, from the thrust commanded over the period that ends now."""
        if self.thrust.enabled:
            self.thrust.update(vehicle.velocity[2], vehicle.rotation[2, 2], self._thrust_cmd)
        return self.estimator.update(vehicle.velocity, self._thrust_acc(vehicle))

    def hold_command(
        self,
        vehicle: VehicleState,
        p_hold: NDArray[np.float64],
        yaw: float,
        axis_states: Mapping[str, NDArray[np.float64]] | None = None,
        v_hold: NDArray[np.float64] | None = None,
        speed_max: float = np.inf,
    ) -> Command:
        """Position hold (a PD law through the same command mapping), or tracking of a moving point.

        The vehicle hovers where the landing is enabled, as in the paper's experiments (meanwhile the
        disturbance estimate converges), or follows a point moving at ``v_hold`` (the approach). u =
        (theta_dot, phi_dot, a_z) with a_des = -k_p e - k_d (v - v_hold), the tilt states driven to a_des / g
        with the time constant ``control.hold_tilt_tau``; the horizontal position error is capped at
        ``speed_max k_d / k_p``, so the closing speed settles at ``speed_max`` at most.

        Parameters
        ----------
        vehicle : VehicleState
        p_hold : (3,) array_like  [m]
        yaw : float  [rad]
        axis_states : mapping, optional
            Exact axis states (a plant that is eq. 11 itself) instead of those derived from ``vehicle``.
        v_hold : (3,) array_like  [m/s], optional
            Velocity of the held point (default 0).
        speed_max : float  [m/s]
            Largest horizontal closing speed.
        """
        c = self.cfg.control
        x = self.axis_states(vehicle) if axis_states is None else dict(axis_states)
        self.last_axis_states = x
        e = np.asarray(vehicle.position, float) - np.asarray(p_hold, float)
        cap = speed_max * c.hold_kd / c.hold_kp
        norm = float(np.hypot(e[0], e[1]))
        if norm > cap:
            e[:2] *= cap / norm
        vel = np.asarray(vehicle.velocity, float)
        if v_hold is not None:
            vel = vel - np.asarray(v_hold, float)
        a_des = -c.hold_kp * e - c.hold_kd * vel
        theta_dot = (a_des[0] / GRAVITY - x["x"][2]) / c.hold_tilt_tau
        phi_dot = (-a_des[1] / GRAVITY - x["y"][2]) / c.hold_tilt_tau
        u = np.clip(np.array([theta_dot, phi_dot, a_des[2]]), -self._u_max, self._u_max)
        return self._command(u, x, vehicle, self.yaw_rate(vehicle, yaw, 0.0))

    def yaw_rate(self, vehicle: VehicleState, yaw_ref: float, yaw_rate_ref: float) -> float:
        """Yaw PD to the reference yaw, its rate fed forward (clipped to ``control.max_yaw_rate``)."""
        c = self.cfg.control
        psi = float(vehicle.euler[2])
        err = (yaw_ref - psi + math.pi) % (2 * math.pi) - math.pi
        try:
            psi_dot = float(body_rates_to_euler_rates(vehicle.euler, vehicle.body_rates)[2])
        except ValueError:
            psi_dot = 0.0
        cmd = yaw_rate_ref + c.yaw_kp * err + c.yaw_kd * (yaw_rate_ref - psi_dot)
        return float(np.clip(cmd, -c.max_yaw_rate, c.max_yaw_rate))

    def step(
        self,
        vehicle: VehicleState,
        ref: LandingReference,
        axis_states: Mapping[str, NDArray[np.float64]] | None = None,
        slope: Mapping[str, NDArray[np.float64]] | None = None,
        exact: bool | None = None,
    ) -> ControlOutput:
        """Compute the command for the current vehicle state and landing reference (eq. 3, 6, 13).

        Parameters
        ----------
        vehicle : VehicleState
        ref : LandingReference
            r(k + j), j = 0..N_max, with the deck tilt and yaw.
        axis_states : mapping, optional
            Exact axis states (a plant that is eq. 11 itself) instead of those derived from ``vehicle``.
        slope : mapping of str -> ndarray, optional
            Time-to-go reference offset per axis (:meth:`RobustVHMPC.step`); None: the paper's problem.
        exact : bool, optional
            The axis states are those of a plant that is eq. (11) itself, without the drag and estimate
            terms of :meth:`axis_states`, so the reference keeps the deck's flat tilt whatever
            ``control.tilt_reference`` says. Default: ``axis_states`` was given.
        """
        exact = axis_states is not None if exact is None else exact
        x = self.axis_states(vehicle) if axis_states is None else dict(axis_states)
        self.last_axis_states = x
        if self.cfg.control.tilt_reference == "attitude" and not exact:
            rx, ry = attitude_tilt_reference(ref, self.cfg.control.drag_rate, self.d_hat)
        else:
            rx, ry = flat_tilt_reference(ref)
        r = {"x": rx, "y": ry, "z": ref.z}
        res = self.mpc.step(x, r) if slope is None else self.mpc.step(x, r, slope=slope)
        u = np.array([res.u["x"][0], res.u["y"][0], res.u["z"][0]])
        yaw_cmd = self.yaw_rate(vehicle, float(ref.yaw[0]), float(ref.yaw_rate[0]))
        cmd = self._command(u, x, vehicle, yaw_cmd)
        return ControlOutput(command=cmd, mpc=res, x=x, yaw_rate_cmd=yaw_cmd, ref=r, d_hat=self.d_hat.copy())
