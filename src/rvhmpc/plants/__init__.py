"""Plants: the simulated vehicles the controller drives, and touchdown detection on the moving deck.

* :class:`Plant` -- the protocol (``reset``, ``step(cmd, duration)``, ``state``, ``mass``,
  ``exact_axis_states``) (:mod:`rvhmpc.plants.base`); the value types :class:`VehicleState` and
  :class:`Command` come from :mod:`rvhmpc.types`.
* :class:`LinearPlant` -- the exactly discretised decoupled model of eq. (11) with additive
  disturbances (:mod:`rvhmpc.plants.linear`).
* :class:`RotorPyPlant` -- the nonlinear RotorPy multirotor with wind (:mod:`rvhmpc.plants.rotorpy_plant`;
  needs the ``sim`` extra, imported only when used).
* :func:`rotorpy_params` -- the configured vehicle (``cfg.vehicle``) as RotorPy parameters
  (:mod:`rvhmpc.plants.vehicle`).
* :class:`TouchdownDetector` and its :class:`TouchdownReport` (:mod:`rvhmpc.plants.touchdown`).
"""

from rvhmpc.plants.base import (
    Command,
    Plant,
    VehicleState,
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
)
from rvhmpc.plants.linear import LinearPlant, UniformBoxDisturbance
from rvhmpc.plants.rotorpy_plant import Integrator, RotorPyPlant, WindKind, make_wind
from rvhmpc.plants.touchdown import (
    TouchdownCriterion,
    TouchdownDetector,
    TouchdownReport,
    deck_angular_velocity,
)
from rvhmpc.plants.vehicle import rotorpy_params
from rvhmpc.plants.wind import WindField

__all__ = [
    "Command",
    "Integrator",
    "LinearPlant",
    "Plant",
    "RotorPyPlant",
    "TouchdownCriterion",
    "TouchdownDetector",
    "TouchdownReport",
    "UniformBoxDisturbance",
    "VehicleState",
    "WindField",
    "WindKind",
    "body_rates_to_euler_rates",
    "deck_angular_velocity",
    "euler_rates_to_body_rates",
    "make_wind",
    "rotorpy_params",
]
