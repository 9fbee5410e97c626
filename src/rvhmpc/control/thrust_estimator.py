"""In-flight estimate of the thrust gain: the thrust-to-weight error of the controller's model.

The controller maps a vertical acceleration to a collective thrust through ``vehicle.mass`` and assumes
the thrust it commands is the thrust it gets. A payload it is not told of, weaker motors or battery sag
break this by a factor, the *thrust gain*

    k = (specific thrust obtained) / (T_cmd / m),   m = vehicle.mass,

(k = thrust_scale / mass_scale for the simulated plant of ``[plant]``). An additive disturbance estimate
cannot remove a multiplicative error: the horizontal acceleration per unit of tilt is k T / m too. As
PX4's hover-thrust estimator does (``mc_hover_thrust_estimator``: a one-state Kalman filter of the
hover thrust from the vertical acceleration), the gain is estimated from the vertical axis. Over each
control period of length dt, with the thrust T held over it and the thrust-axis z components b3_z at
its ends, the vertical motion gives one measurement of k,

    k_meas = ((v_z,k - v_z,k-1) / dt + g + c_z (v_z,k + v_z,k-1) / 2) / ((T / m) (b3_z,k + b3_z,k-1) / 2),

(c_z the known vertical drag rate, ``control.drag_rate_z``) and the estimate follows it through a
first-order filter, the steady-state form of PX4's filter (whose Kalman gain settles to a constant),

    k_k = clip(k_k-1 + clip(alpha (k_meas - k_k-1), +-rate dt), k_min, k_max),   alpha = dt / tau,

skipped when the held thrust is below ``MIN_THRUST_FRACTION`` of the weight (no information). The
controller (:class:`~rvhmpc.control.UAVController`) uses k in the thrust map, T = m f_z / (k b3_z), so
the thrust obtained is the one planned and the horizontal acceleration per tilt, k T b3_x / m, is the
model's; in the disturbance estimator's model of the held thrust acceleration, k T b3 / m; and, since
the vertical residual is now the gain's, the disturbance estimate keeps its horizontal components only.
With a constant true gain k* and no noise the estimate converges geometrically,
k_n = k* + (k_0 - k*) (1 - alpha)^n (as long as neither bound is active).
"""

from __future__ import annotations

import numpy as np

from rvhmpc.config import Config
from rvhmpc.constants import GRAVITY

__all__ = ["MIN_THRUST_FRACTION", "ThrustEstimator"]

#: A period whose held specific thrust is below this fraction of g carries no measurement.
MIN_THRUST_FRACTION = 0.3


class ThrustEstimator:
    """First-order estimate of the thrust gain k [-] (module docstring); k = 1 is the model.

    Parameters
    ----------
    dt : float  [s]
        Period of the updates (the control period).
    tau : float  [s]
        Time constant of the filter.
    mass : float  [kg]
        The controller's mass (``vehicle.mass``).
    drag_rate_z : float  [1/s]
        Known linear vertical drag rate.
    bounds : (2,) tuple of float  [-]
        (k_min, k_max).
    rate_max : float  [1/s]
        Bound on the change of k per second.
    enabled : bool
        False: k stays 1 and :meth:`update` does nothing.
    """

    def __init__(
        self,
        dt: float,
        tau: float,
        mass: float,
        drag_rate_z: float,
        bounds: tuple[float, float],
        rate_max: float,
        enabled: bool = True,
    ) -> None:
        self.dt = float(dt)
        self.tau = float(tau)
        self.mass = float(mass)
        self.drag_rate_z = float(drag_rate_z)
        self.bounds = (float(bounds[0]), float(bounds[1]))
        self.step_max = float(rate_max) * self.dt
        self.enabled = bool(enabled)
        self.reset()

    @classmethod
    def from_config(cls, cfg: Config) -> ThrustEstimator:
        """The estimator of ``cfg.control`` (``thrust_estimate``, ``thrust_estimate_tau``,
        ``thrust_gain_bounds``, ``thrust_gain_rate_max``) for ``cfg.vehicle.mass``."""
        c = cfg.control
        return cls(
            cfg.mpc.dt,
            c.thrust_estimate_tau,
            cfg.vehicle.mass,
            c.drag_rate_z,
            c.thrust_gain_bounds,
            c.thrust_gain_rate_max,
            c.thrust_estimate,
        )

    def reset(self) -> None:
        """Back to the model (k = 1), no last sample."""
        self.gain = 1.0
        self._prev: tuple[float, float] | None = None

    def update(self, v_z: float, b3_z: float, thrust: float) -> float:
        """One period's update.

        Parameters
        ----------
        v_z : float  [m/s]
            World vertical velocity now.
        b3_z : float  [-]
            z component of the thrust axis now (world frame).
        thrust : float  [N]
            The collective thrust commanded over the period that ends now.

        Returns
        -------
        float
            The new estimate k [-].
        """
        if not self.enabled:
            return self.gain
        v_z, b3_z = float(v_z), float(b3_z)
        if self._prev is not None:
            v_prev, b3_prev = self._prev
            f = thrust / self.mass * 0.5 * (b3_z + b3_prev)
            if f > MIN_THRUST_FRACTION * GRAVITY:
                acc = (v_z - v_prev) / self.dt + GRAVITY + self.drag_rate_z * 0.5 * (v_z + v_prev)
                step = self.dt / self.tau * (acc / f - self.gain)
                step = float(np.clip(step, -self.step_max, self.step_max))
                self.gain = float(np.clip(self.gain + step, *self.bounds))
        self._prev = (v_z, b3_z)
        return self.gain
