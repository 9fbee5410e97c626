"""The vehicle state the controller is given: the true state delayed, biased and noisy (``[state_estimate]``).

:class:`StateEstimate` is the ``state_sensor`` of :func:`rvhmpc.experiments.simulate.simulate`: called
once per control step with the true state at that step, it returns what an onboard estimator would
report,

    seen(t) = true(t - latency) + bias + n,   n ~ N(0, diag(sigma^2)) drawn once per call,

on the position, velocity and Euler angles (roll, pitch, yaw; the body rates are delayed, not noised).
The delayed state comes from the buffer of the true states it was called with (the control steps),
interpolated linearly between the two samples around t - latency (the yaw difference taken on the
circle); before the first sample is ``latency`` old the oldest one is given. The seen state carries its
age: its time stamp is the time of the true state it reports, so the pilot's staleness check
(``mission.max_state_age``) sees the latency.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config, StateEstimateConfig
from rvhmpc.types import VehicleState

__all__ = ["StateEstimate"]

#: Times closer than this are the same instant [s].
TIME_EPS = 1e-9


class StateEstimate:
    """``(t, true_state) -> seen_state``: the state the controller sees (module docstring).

    Parameters
    ----------
    spec : StateEstimateConfig
        Noise standard deviations, latency and bias (``cfg.state_estimate``).
    rng : numpy.random.Generator
        Source of the noise (one draw of 9 normals per call, whatever the standard deviations).

    Examples
    --------
    >>> import numpy as np, dataclasses
    >>> from rvhmpc.config import load_config
    >>> cfg = load_config()
    >>> cfg = dataclasses.replace(cfg, state_estimate=dataclasses.replace(cfg.state_estimate, latency=0.05))
    >>> see = StateEstimate.from_config(cfg, np.random.default_rng(0))
    >>> s0 = VehicleState.hover(np.zeros(3), t=0.0)
    >>> s1 = VehicleState.hover(np.ones(3), t=0.05)
    >>> see(0.0, s0).position.tolist(), see(0.05, s1).position.tolist()
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    """

    def __init__(self, spec: StateEstimateConfig, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self._std = np.repeat(
            [spec.position_std, spec.velocity_std, math.radians(spec.attitude_std_deg)], 3
        ).astype(float)
        self._pos_bias = np.asarray(spec.position_bias, float)
        self._vel_bias = np.asarray(spec.velocity_bias, float)
        self._buffer: deque[VehicleState] = deque()

    @classmethod
    def from_config(cls, cfg: Config, rng: np.random.Generator) -> StateEstimate | None:
        """The state estimate of ``cfg.state_estimate``; None when it is exact (the true state is given)."""
        if cfg.state_estimate.exact:
            return None
        return cls(cfg.state_estimate, rng)

    def reset(self) -> None:
        """Forget the buffered states."""
        self._buffer.clear()

    def __call__(self, t: float, true_state: VehicleState) -> VehicleState:
        """The state seen at ``t`` [s], given the true state now (module docstring)."""
        self._buffer.append(true_state)
        delayed = self._delayed(t - self.spec.latency)
        n = self._rng.standard_normal(9) * self._std
        return VehicleState.from_euler(
            delayed.t,
            delayed.position + self._pos_bias + n[0:3],
            delayed.velocity + self._vel_bias + n[3:6],
            delayed.euler + n[6:9],
            delayed.body_rates,
        )

    def _delayed(self, t_seen: float) -> VehicleState:
        """The true state at ``t_seen`` interpolated from the buffer (older samples not needed dropped)."""
        buf = self._buffer
        while len(buf) >= 2 and buf[1].t <= t_seen + TIME_EPS:
            buf.popleft()
        a = buf[0]
        if len(buf) == 1 or t_seen <= a.t + TIME_EPS:
            return a
        b = buf[1]
        w = (t_seen - a.t) / (b.t - a.t)
        return VehicleState.from_euler(
            t_seen,
            _lerp(a.position, b.position, w),
            _lerp(a.velocity, b.velocity, w),
            a.euler + w * _angle_diff(b.euler, a.euler),
            _lerp(a.body_rates, b.body_rates, w),
        )


def _lerp(a: NDArray[np.float64], b: NDArray[np.float64], w: float) -> NDArray[np.float64]:
    return (1.0 - w) * np.asarray(a, float) + w * np.asarray(b, float)


def _angle_diff(b: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
    """b - a on the circle, in (-pi, pi]."""
    d = np.asarray(b, float) - np.asarray(a, float)
    return (d + math.pi) % (2.0 * math.pi) - math.pi
