"""The schedule of a landing: observe the deck, hold, engage, give up.

On the session's clock, with the engage at ``engage`` (0 in a simulation):

============  ==========================================================================================
from          what happens
============  ==========================================================================================
``-observe``  the deck is measured and fed to the pilot's deck predictor (it converges before the run)
``-hold``     the pilot steps: it holds a position (the disturbance estimate converges)
``engage``    the landing is engaged: the pilot approaches until a horizon is feasible, commits and lands
``t_max``     after the engage, no touchdown ends the run (never feasible, or a timeout: the judge,
              :mod:`rvhmpc.mission.judge`)
============  ==========================================================================================

Built from ``[mission]`` (:meth:`Schedule.from_config`): the same schedule steers a simulation and a
flight; ``[scenario]`` describes only the simulated world. (A flight's observation before it takes the
vehicle is the bridge's own, ``bridge.observe_time``.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rvhmpc.config import MissionConfig
from rvhmpc.errors import ConfigError

__all__ = ["SAME_INSTANT", "Schedule"]

#: Times closer than this are the same instant of the schedule [s].
SAME_INSTANT = 1e-9


@dataclass(frozen=True)
class Schedule:
    """When a landing observes, holds, engages and gives up (module docstring).

    Attributes
    ----------
    observe : float  [s]
        Deck observation before the engage (``mission.observe_time``).
    hold : float  [s]
        Position hold before the engage (``mission.hover_time``).
    t_max : float  [s]
        Longest landing after the engage (``mission.t_max``).
    engage : float  [s]
        Time of the engage on the session's clock.
    """

    observe: float
    hold: float
    t_max: float
    engage: float = 0.0

    def __post_init__(self) -> None:
        if not (self.observe >= 0 and self.hold >= 0 and math.isfinite(self.observe + self.hold)):
            raise ConfigError(f"Schedule: observe and hold must be finite and >= 0, got {self}")
        if not (self.t_max > 0 and math.isfinite(self.t_max)):
            raise ConfigError(f"Schedule.t_max: must be finite and > 0, got {self.t_max}")

    @classmethod
    def from_config(cls, mission: MissionConfig, engage: float = 0.0) -> Schedule:
        """The schedule of ``[mission]`` (``observe_time``, ``hover_time``, ``t_max``)."""
        return cls(mission.observe_time, mission.hover_time, mission.t_max, engage)

    # ------------------------------------------------------------------ at the control rate
    def steps(self, dt: float) -> range:
        """Indices k of the control steps at t = engage + k dt [s], from the first observation or hold
        step (k < 0) to the last step before ``t_max`` (``dt``: the control period [s])."""
        first = max(self.observe_steps(dt), self.hold_steps(dt))
        return range(-first, int(math.ceil(self.t_max / dt)))

    def time(self, k: int, dt: float) -> float:
        """t = engage + k dt [s] of step k."""
        return self.engage + k * dt

    def observe_steps(self, dt: float) -> int:
        """Control steps of deck observation before the engage."""
        return int(round(self.observe / dt))

    def hold_steps(self, dt: float) -> int:
        """Control steps of position hold before the engage."""
        return int(round(self.hold / dt))

    def start_time(self, dt: float) -> float:
        """Time of the first hold step [s]: where a simulated vehicle starts."""
        return self.time(-self.hold_steps(dt), dt)

    # ------------------------------------------------------------------ on a wall clock
    def engage_due(self, held: float) -> bool:
        """The hold has lasted ``held`` [s]: time to engage."""
        return held >= self.hold - SAME_INSTANT

    def expired(self, since_engage: float) -> bool:
        """``since_engage`` [s] after the engage without a touchdown: past ``t_max``."""
        return since_engage > self.t_max
