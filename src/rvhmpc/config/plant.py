"""The realistic vehicle: how the simulated plant departs from ``[vehicle]`` and what the controller sees.

``[vehicle]`` is the controller's model of the vehicle (and, with every departure below at its neutral
value, the simulated vehicle too). ``[plant]`` holds the departures of the *simulated* vehicle from it -
a payload the controller is not told of, weaker motors, more drag, a slower rate loop - and
``[state_estimate]`` the errors of the vehicle state the controller is given (noise, latency, bias).
The controller reads ``[vehicle]`` only; these two sections reach only the simulated plant
(:func:`rvhmpc.plants.vehicle.plant_vehicle`) and the state the pilot is fed
(:class:`rvhmpc.plants.state_estimate.StateEstimate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rvhmpc.errors import ConfigError

__all__ = ["PlantConfig", "StateEstimateConfig"]

#: Range of every scale of ``[plant]`` [-].
SCALE_RANGE = (0.2, 5.0)


def _scale(name: str, value: float, lo: float = SCALE_RANGE[0], hi: float = SCALE_RANGE[1]) -> None:
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(f"{name}: must be a factor in [{lo}, {hi}] (1 = as [vehicle]), got {value!r}")


def _std(name: str, value: float, hi: float) -> None:
    if not (math.isfinite(value) and 0.0 <= value <= hi):
        raise ConfigError(f"{name}: must be in [0, {hi}] (0 = none), got {value!r}")


@dataclass(frozen=True)
class PlantConfig:
    """Departures of the simulated vehicle from ``[vehicle]`` (1.0 = none), RotorPy plant only.

    The linear plant is eq. (11) itself, driven by the axis inputs, and ignores these factors.
    """

    mass_scale: float
    """Simulated mass over ``vehicle.mass`` [-] (a payload the controller is not told of; the inertia
    is kept)."""
    thrust_scale: float
    """Thrust (and rotor torque) of the simulated rotors at the same command over the model's [-]: the
    rotor-speed command of the mixer is the one of ``vehicle.k_eta``, the rotors produce
    ``thrust_scale k_eta omega^2`` (weaker motors, battery sag); the thrust limit scales with it, and so
    do the body moments and with them the gain of the body-rate loop (``rate_gain_scale = 1 /
    thrust_scale`` keeps the loop's gain)."""
    drag_scale: float
    """Factor on the simulated parasitic drag (``vehicle.drag_coefficients``) and rotor drag
    (``vehicle.k_d``, ``vehicle.k_z``) [-]."""
    rate_gain_scale: float
    """Factor on the simulated body-rate loop gains (``vehicle.rate_gains``) [-] (< 1: a slower loop)."""
    motor_time_constant_scale: float
    """Factor on the simulated motor time constant (``vehicle.tau_m``) [-]."""

    def __post_init__(self) -> None:
        for name in ("mass_scale", "thrust_scale", "drag_scale", "rate_gain_scale"):
            _scale(name, getattr(self, name))
        _scale("motor_time_constant_scale", self.motor_time_constant_scale, 0.2, 4.0)

    @property
    def neutral(self) -> bool:
        """Every factor is 1: the simulated vehicle is ``[vehicle]``."""
        return all(
            getattr(self, n) == 1.0
            for n in (
                "mass_scale",
                "thrust_scale",
                "drag_scale",
                "rate_gain_scale",
                "motor_time_constant_scale",
            )
        )


@dataclass(frozen=True)
class StateEstimateConfig:
    """Errors of the vehicle state the controller is given (0 = the exact, current state).

    The seen state at time t is the true state at t - ``latency`` (the true states of the control steps,
    interpolated linearly; the attitude by its Euler angles), plus a constant ``bias`` and white
    Gaussian noise drawn once per control step.
    """

    position_std: float
    """Standard deviation of the position noise, per world axis [m]."""
    velocity_std: float
    """Standard deviation of the velocity noise, per world axis [m/s]."""
    attitude_std_deg: float
    """Standard deviation of the attitude noise, per Euler angle (roll, pitch, yaw) [deg]."""
    latency: float
    """Age of the state the controller is given [s] (0 = none)."""
    position_bias: tuple[float, float, float]
    """Constant world-frame position offset of the seen state [m]."""
    velocity_bias: tuple[float, float, float]
    """Constant world-frame velocity offset of the seen state [m/s]."""

    def __post_init__(self) -> None:
        _std("position_std", self.position_std, 1.0)
        _std("velocity_std", self.velocity_std, 2.0)
        _std("attitude_std_deg", self.attitude_std_deg, 10.0)
        _std("latency", self.latency, 0.5)
        for name, hi in (("position_bias", 1.0), ("velocity_bias", 1.0)):
            if any(not (math.isfinite(v) and abs(v) <= hi) for v in getattr(self, name)):
                raise ConfigError(
                    f"{name}: every component must be in [-{hi}, {hi}], got {getattr(self, name)}"
                )

    @property
    def exact(self) -> bool:
        """The controller sees the exact, current state."""
        return (
            self.position_std == 0.0
            and self.velocity_std == 0.0
            and self.attitude_std_deg == 0.0
            and self.latency == 0.0
            and not any(self.position_bias)
            and not any(self.velocity_bias)
        )
