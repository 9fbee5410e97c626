"""Plants: the simulated vehicles the controller drives (touchdown detection is the landing's:
:mod:`rvhmpc.mission.touchdown`).

* :class:`Plant` -- the protocol (``reset``, ``step(cmd, duration)``, ``state``, ``mass``,
  ``exact_axis_states``) (:mod:`rvhmpc.plants.base`); the value types :class:`VehicleState` and
  :class:`Command` come from :mod:`rvhmpc.types`.
* :class:`LinearPlant` -- the exactly discretised decoupled model of eq. (11) with additive
  disturbances (:mod:`rvhmpc.plants.linear`).
* :class:`RotorPyPlant` -- the nonlinear RotorPy multirotor with wind (:mod:`rvhmpc.plants.rotorpy_plant`;
  needs the ``sim`` extra, imported only when used).
* :func:`rotorpy_params` -- the configured vehicle (``cfg.vehicle``) as RotorPy parameters
  (:mod:`rvhmpc.plants.vehicle`).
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
from rvhmpc.plants.vehicle import rotorpy_params
from rvhmpc.plants.wind import WindField

__all__ = [
    "Command",
    "Integrator",
    "LinearPlant",
    "Plant",
    "RotorPyPlant",
    "UniformBoxDisturbance",
    "VehicleState",
    "WindField",
    "WindKind",
    "body_rates_to_euler_rates",
    "euler_rates_to_body_rates",
    "make_wind",
    "rotorpy_params",
]
