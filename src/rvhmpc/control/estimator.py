"""Estimate of the unmodelled acceleration (wind, drag error, thrust error) from the velocity change.

Over each period the residual between the measured acceleration (v_k - v_{k-1}) / dt and the one the
model explains (the held thrust along the thrust axis, the known drag, gravity; trapezoidal averages) is
low-pass filtered,

    d_k = (1 - alpha) d_{k-1} + alpha ((v_k - v_{k-1}) / dt - a_model),   alpha = dt / tau,

with each period's change limited to ``control.disturbance_rate_max`` dt (the change enters the tilt states
as a tilt-rate disturbance, which the tube's W must cover) and the estimate clipped to
``control.disturbance_max`` per component. The controller folds it in like the known drag (a
feed-forward; see :mod:`rvhmpc.control`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.constants import GRAVITY

__all__ = ["DisturbanceEstimator"]


class DisturbanceEstimator:
    """First-order estimate d_hat (3,) [m/s^2] of the unknown acceleration, world frame.

    Parameters
    ----------
    dt : float  [s]
        Period of the updates (the control period).
    tau : float  [s]
        Time constant; 0 turns the estimator off (d_hat stays 0).
    drag_rates : (3,) array_like  [1/s]
        Known linear drag rates (x, y, z) the model already explains.
    bound : float  [m/s^2]
        Bound on each component of the estimate.
    rate_max : float  [m/s^3]
        Bound on the change of each component per second (inf: none).
    vertical : bool
        Estimate the vertical component too (False: it stays 0, the thrust-gain estimate of
        :mod:`rvhmpc.control.thrust_estimator` takes the vertical residual).
    """

    def __init__(
        self,
        dt: float,
        tau: float,
        drag_rates: NDArray[np.float64],
        bound: float,
        rate_max: float = np.inf,
        vertical: bool = True,
    ) -> None:
        self.dt = float(dt)
        self.tau = float(tau)
        self.drag_rates = np.asarray(drag_rates, dtype=float)
        self.bound = float(bound)
        self.step_max = float(rate_max) * self.dt
        self.vertical = bool(vertical)
        self.reset()

    @classmethod
    def from_config(cls, cfg: Config) -> DisturbanceEstimator:
        c = cfg.control
        return cls(
            cfg.mpc.dt,
            c.disturbance_observer_tau,
            np.array([c.drag_rate, c.drag_rate, c.drag_rate_z]),
            c.disturbance_max,
            c.disturbance_rate_max,
            vertical=not c.thrust_estimate,
        )

    def reset(self) -> None:
        """Forget the estimate and the last sample."""
        self.d_hat = np.zeros(3)
        self._prev: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def update(self, velocity: NDArray[np.float64], thrust_acc: NDArray[np.float64]) -> NDArray[np.float64]:
        """One period's update from the velocity and the thrust acceleration held over the next period.

        Parameters
        ----------
        velocity : (3,) ndarray  [m/s]
            World velocity now.
        thrust_acc : (3,) ndarray  [m/s^2]
            World acceleration of the thrust now held, T b3 / m.

        Returns
        -------
        (3,) ndarray  [m/s^2]
            The new estimate.
        """
        vel = np.asarray(velocity, float)
        if self.tau > 0 and self._prev is not None:
            vel_prev, acc_prev = self._prev
            drag = self.drag_rates * 0.5 * (vel + vel_prev)
            a_model = 0.5 * (thrust_acc + acc_prev) - drag - np.array([0.0, 0.0, GRAVITY])
            alpha = min(1.0, self.dt / self.tau)
            resid = (vel - vel_prev) / self.dt - a_model
            step = np.clip(alpha * (resid - self.d_hat), -self.step_max, self.step_max)
            self.d_hat = np.clip(self.d_hat + step, -self.bound, self.bound)
            if not self.vertical:
                self.d_hat[2] = 0.0
        self._prev = (vel, thrust_acc)
        return self.d_hat
