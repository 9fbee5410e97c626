"""Latency compensation: the state at the time the command being computed takes effect.

On an onboard computer the command computed from the measurement at t_k reaches the vehicle at
t_k + d (solve time, link, autopilot). With ``control.delay_compensation = d`` > 0 the pilot plans from
the state predicted at t_k + d: the commands already issued in the last d seconds are still to take
effect over [t_k, t_k + d] (each at its own t_i + d), and the axis models of eq. (11) carry the measured
axis states through them exactly (ZOH per segment). The reference is then built for t_k + d. A vehicle
state consistent with the prediction (position, velocity, the thrust axis of the predicted tilt states,
the heading turned at the commanded yaw rate) goes to the command mapping, which needs the attitude the
command starts from.
"""

from __future__ import annotations

from collections import deque
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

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
        """
        xs = {a: np.asarray(v, dtype=float).copy() for a, v in x.items()}
        if not self.active:
            return t, vehicle, xs
        yaw = float(vehicle.euler[2])
        rates = np.asarray(vehicle.body_rates, dtype=float)
        for cmd, h in self._segments(t):
            for i, a in enumerate(AXES):
                m = self._models[a]
                Ad, Bd = zoh(m.A, m.B, h)
                xs[a] = Ad @ xs[a] + Bd[:, 0] * float(cmd.axis_inputs[i])
            yaw += float(cmd.body_rates[2]) * h
            rates = np.asarray(cmd.body_rates, dtype=float)
        p = np.array([xs["x"][0], xs["y"][0], xs["z"][0]])
        v = np.array([xs["x"][1], xs["y"][1], xs["z"][1]])
        c = self.drag_rate
        b3 = np.array(
            [
                xs["x"][2] + (c * v[0] - d_hat[0]) / GRAVITY,
                -xs["y"][2] + (c * v[1] - d_hat[1]) / GRAVITY,
                1.0,
            ]
        )
        euler = euler_from_thrust_axis(b3, yaw)
        return t + self.delay, VehicleState.from_euler(t + self.delay, p, v, euler, rates), xs
