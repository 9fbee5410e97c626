"""The wind field of a run (``[wind]``): mean + sinusoid + a 1 - cos gust + Dryden-style turbulence.

    w(t) = mean + A sin(2 pi f t) + G g(t) + u(t),
    g(t) = (1 - cos(2 pi (t - t_g) / T)) / 2 for t in [t_g, t_g + T], else 0,

world frame [m/s]. The gust starts ``gust_start`` seconds after the landing is committed
(:meth:`WindField.start_gust`, called by the simulation when the pilot commits); without a commit it never
blows. The turbulence u is, per axis, a first-order Gauss-Markov process of standard deviation sigma
(``turbulence``) and correlation time L / V (``turbulence_length`` over the mean wind speed, at least
1 m/s): the low-order form of the Dryden spectrum used for low-altitude flight. It is generated on a
fixed time grid (``TURBULENCE_DT``) from its own seeded generator and held between grid points, so a run
re-runs to the same numbers whatever the physics step. The field implements RotorPy's wind interface
(``update(t, position) -> (3,)``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import WindConfig

__all__ = ["TURBULENCE_DT", "WindField"]

#: Grid step of the turbulence process [s].
TURBULENCE_DT = 0.01
#: Smallest advection speed used for the turbulence's correlation time [m/s].
MIN_ADVECTION_SPEED = 1.0


class WindField:
    """Wind velocity of a run (module docstring).

    Parameters
    ----------
    cfg : WindConfig
    rng : numpy.random.Generator
        Generator of the turbulence (used only when ``cfg.turbulence > 0``).
    """

    def __init__(self, cfg: WindConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self._mean = np.asarray(cfg.mean, dtype=float)
        self._amp = np.asarray(cfg.sinusoid_amplitude, dtype=float)
        self._gust = np.asarray(cfg.gust_amplitude, dtype=float)
        self._t_gust: float | None = None
        self._rng = rng
        speed = max(float(np.linalg.norm(self._mean)), MIN_ADVECTION_SPEED)
        self.correlation_time = cfg.turbulence_length / speed
        self._a = math.exp(-TURBULENCE_DT / self.correlation_time)
        self._u = np.zeros(3)
        self._k = -1  # index of the grid point held in _u
        self._t0: float | None = None

    @property
    def calm(self) -> bool:
        """True when every part of the field is zero."""
        c = self.cfg
        return not (self._mean.any() or self._amp.any() or self._gust.any() or c.turbulence > 0)

    def start_gust(self, t_commit: float) -> None:
        """Schedule the gust ``gust_start`` seconds after ``t_commit`` [s] (the first call counts)."""
        if self._t_gust is None:
            self._t_gust = float(t_commit) + self.cfg.gust_start

    def gust(self, t: float) -> NDArray[np.float64]:
        """(3,) gust part at ``t`` [m/s]."""
        if self._t_gust is None or not self._gust.any():
            return np.zeros(3)
        s = (t - self._t_gust) / self.cfg.gust_duration
        if not 0.0 <= s <= 1.0:
            return np.zeros(3)
        return self._gust * 0.5 * (1.0 - math.cos(2.0 * math.pi * s))

    def _turbulence(self, t: float) -> NDArray[np.float64]:
        sigma = self.cfg.turbulence
        if sigma <= 0:
            return np.zeros(3)
        if self._t0 is None:
            self._t0 = float(t)
            self._u = sigma * self._rng.standard_normal(3)  # stationary start
            self._k = 0
        k = int(math.floor((t - self._t0) / TURBULENCE_DT + 1e-9))
        q = sigma * math.sqrt(1.0 - self._a**2)
        while self._k < k:  # advance the process to the grid point at or before t (forward only)
            self._u = self._a * self._u + q * self._rng.standard_normal(3)
            self._k += 1
        return self._u.copy()

    def update(self, t: float, position: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """(3,) wind velocity at time ``t`` [s] (uniform in space: ``position`` is not used)."""
        w = self._mean + self._amp * math.sin(2.0 * math.pi * self.cfg.sinusoid_frequency * t)
        return w + self.gust(t) + self._turbulence(t)
