"""Latency compensation: the state at the time the command being computed takes effect.

On an onboard computer the command computed from the measurement at t_k reaches the vehicle at
t_k + d (solve time, link, autopilot). With ``control.delay_compensation = d`` > 0 the pilot plans from
the state predicted at t_k + d: the commands already issued in the last d seconds are still to take
effect over [t_k, t_k + d] (each at its own t_i + d). The reference is then built for t_k + d, and the
command mapping starts from the predicted vehicle state. Per segment of [t_k, t_k + d] with one command in
force:

* a plant that *is* eq. (11) (exact axis states given) realises the axis inputs exactly: the axis models
  carry the states through them (ZOH);
* a physical vehicle executes the commanded body rates through its rate loop (first-order, time constant
  ``control.rate_time_constant``, the rates already clipped to the vehicle's limits by the pilot): the
  attitude is rotated by the integrated rates, the tilt states' inputs are the realised change rates of
  the thrust-axis ratios (theta_dot = d/dt(b3_x / b3_z) - c theta in the hover sense, with the known drag
  rate c), the vertical input the acceleration of the commanded thrust along the predicted thrust axis;
  the axis models then carry position and velocity through them. Using what the vehicle will do rather
  than what was planned matters when a command saturates: a prediction that assumed the planned tilt
  rate would mislead every following step.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Mapping

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rvhmpc.config import Config
from rvhmpc.constants import GRAVITY
from rvhmpc.models import AXES, axis_model, zoh
from rvhmpc.rotations import euler_from_thrust_axis
from rvhmpc.types import Command, VehicleState

__all__ = ["LatencyPredictor"]

#: Times closer than this are the same instant [s].
TIME_EPS = 1e-9


class LatencyPredictor:
    """Predicts the axis states at t + ``control.delay_compensation`` (module docstring).

    Parameters
    ----------
    cfg : Config
    """

    def __init__(self, cfg: Config) -> None:
        self.delay = float(cfg.control.delay_compensation)
        self.drag_rate = float(cfg.control.drag_rate)
        self.drag_rate_z = float(cfg.control.drag_rate_z)
        self.rate_tau = float(cfg.control.rate_time_constant)
        self.mass = float(cfg.vehicle.mass)
        self._models = {a: axis_model(a) for a in AXES}
        self._issued: deque[tuple[float, Command]] = deque()

    @property
    def active(self) -> bool:
        return self.delay > 0.0

    def reset(self) -> None:
        self._issued.clear()

    def issued(self, t: float, command: Command) -> None:
        """Record the command computed at ``t`` [s] (it takes effect at t + delay)."""
        if self.active:
            self._issued.append((float(t), command))
            while len(self._issued) > 2 and self._issued[1][0] + self.delay <= t - self.delay:
                self._issued.popleft()  # superseded before the prediction window starts

    def _segments(self, t: float) -> list[tuple[Command, float]]:
        """(command in force, duration) over [t, t + delay]."""
        end = t + self.delay
        out: list[tuple[Command, float]] = []
        cmds = list(self._issued)
        for i, (ti, cmd) in enumerate(cmds):
            start = max(ti + self.delay, t)
            stop = min(cmds[i + 1][0] + self.delay, end) if i + 1 < len(cmds) else end
            if stop > start + TIME_EPS:
                out.append((cmd, stop - start))
        return out

    def predict(
        self,
        t: float,
        vehicle: VehicleState,
        x: Mapping[str, NDArray[np.float64]],
        d_hat: NDArray[np.float64],
        exact: bool = False,
    ) -> tuple[float, VehicleState, dict[str, NDArray[np.float64]]]:
        """(t + delay, predicted vehicle state, predicted axis states); the inputs unchanged when inactive.

        Parameters
        ----------
        t : float  [s]
        vehicle : VehicleState
            Measured at t.
        x : mapping of str -> ndarray
            Axis states of ``vehicle`` (eq. 11).
        d_hat : (3,) ndarray  [m/s^2]
            The disturbance estimate folded into the tilt states.
        exact : bool
            ``x`` are a plant's exact axis states (it realises the axis inputs): the ZOH prediction;
            else the physical one (module docstring).
        """
        xs = {a: np.asarray(v, dtype=float).copy() for a, v in x.items()}
        if not self.active:
            return t, vehicle, xs
        segments = self._segments(t)
        if exact:
            return self._predict_exact(t, vehicle, xs, segments, d_hat)
        return self._predict_physical(t, vehicle, xs, segments, d_hat)

    def _zoh(self, xs: dict[str, NDArray[np.float64]], u: NDArray[np.float64], h: float) -> None:
        for i, a in enumerate(AXES):
            m = self._models[a]
            Ad, Bd = zoh(m.A, m.B, h)
            xs[a] = Ad @ xs[a] + Bd[:, 0] * float(u[i])

    def _predict_exact(self, t, vehicle, xs, segments, d_hat):
        yaw = float(vehicle.euler[2])
        rates = np.asarray(vehicle.body_rates, dtype=float)
        for cmd, h in segments:
            self._zoh(xs, cmd.axis_inputs, h)
            yaw += float(cmd.body_rates[2]) * h
            rates = np.asarray(cmd.body_rates, dtype=float)
        p = np.array([xs["x"][0], xs["y"][0], xs["z"][0]])
        v = np.array([xs["x"][1], xs["y"][1], xs["z"][1]])
        c = self.drag_rate
        b3 = np.array(
            [xs["x"][2] + (c * v[0] - d_hat[0]) / GRAVITY, -xs["y"][2] + (c * v[1] - d_hat[1]) / GRAVITY, 1.0]
        )
        euler = euler_from_thrust_axis(b3, yaw)
        return t + self.delay, VehicleState.from_euler(t + self.delay, p, v, euler, rates), xs

    def _predict_physical(self, t, vehicle, xs, segments, d_hat):
        R = vehicle.rotation
        w = np.asarray(vehicle.body_rates, dtype=float)
        c, cz, tau = self.drag_rate, self.drag_rate_z, self.rate_tau
        for cmd, h in segments:
            wc = np.asarray(cmd.body_rates, dtype=float)
            if tau > 0.0:
                e = math.exp(-h / tau)
                rot, w_end = wc * h + (w - wc) * tau * (1.0 - e), wc + (w - wc) * e
            else:
                rot, w_end = wc * h, wc
            R_end = R @ Rotation.from_rotvec(rot).as_matrix()
            gx0, gy0 = R[0, 2] / R[2, 2], R[1, 2] / R[2, 2]
            gx1, gy1 = R_end[0, 2] / R_end[2, 2], R_end[1, 2] / R_end[2, 2]
            u = np.array(
                [
                    (gx1 - gx0) / h - c * xs["x"][2],
                    -(gy1 - gy0) / h - c * xs["y"][2],
                    cmd.thrust * R[2, 2] / self.mass - GRAVITY - cz * xs["z"][1] + d_hat[2],
                ]
            )
            self._zoh(xs, u, h)
            R, w = R_end, w_end
        p = np.array([xs["x"][0], xs["y"][0], xs["z"][0]])
        v = np.array([xs["x"][1], xs["y"][1], xs["z"][1]])
        q = Rotation.from_matrix(R).as_quat()
        return t + self.delay, VehicleState.from_quaternion(t + self.delay, p, v, q, w), xs
