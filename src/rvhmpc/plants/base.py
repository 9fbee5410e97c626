"""The :class:`Plant` protocol: what the simulation loop (and a real vehicle) offers the controller.

The value types :class:`~rvhmpc.types.VehicleState` and :class:`~rvhmpc.types.Command` live in
:mod:`rvhmpc.types` (shared by every layer) and are re-exported here.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rvhmpc.rotations import body_rates_to_euler_rates, euler_rates_to_body_rates
from rvhmpc.types import Command, VehicleState

__all__ = [
    "Command",
    "Plant",
    "VehicleState",
    "body_rates_to_euler_rates",
    "euler_rates_to_body_rates",
]


@runtime_checkable
class Plant(Protocol):
    """A simulated (or real) vehicle driven by :class:`Command` at the control rate.

    ``step`` holds the command for ``duration`` seconds (the control period, 0.05 s in the paper, or a
    part of it when a computation delay applies) and returns the state at the end of it.
    """

    @property
    def state(self) -> VehicleState:
        """Current state."""
        ...

    @property
    def mass(self) -> float:
        """Vehicle mass [kg]."""
        ...

    def reset(self, state: VehicleState) -> None:
        """Set the current state (and time ``state.t``)."""
        ...

    def step(self, cmd: Command, duration: float) -> VehicleState:
        """Apply ``cmd`` for ``duration`` [s] (any positive duration) and return the new state."""
        ...

    def exact_axis_states(self) -> dict[str, NDArray[np.float64]] | None:
        """The exact axis states of eq. (11) when the plant *is* that model (the linear plant), else None
        (a physical plant: the controller derives the axis states from :attr:`state`)."""
        ...
