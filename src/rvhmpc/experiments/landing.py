"""One landing, composed from the configuration: ``run_landing(cfg) -> LandingResult``.

config -> tubes (cached) -> the run (:class:`~rvhmpc.experiments.scenario.Scenario`: deck, sensor, start,
wind, plant with the departures of ``cfg.plant``, the state the pilot sees through
``cfg.state_estimate``) -> :class:`~rvhmpc.mission.LandingPilot` ->
:func:`~rvhmpc.experiments.simulate.simulate`.
The vehicle starts hovering at ``scenario.initial_offset`` from the deck centre at t = 0, with the deck's
heading, and holds that point for ``mission.hover_time`` before the landing is engaged at t = 0.
"""

from __future__ import annotations

import logging
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.experiments.scenario import (
    START_CLEARANCE,
    Scenario,
    check_reachable,
    delay_model,
    make_plant,
    start_state,
)
from rvhmpc.mission import LandingPilot, LandingResult, PilotStep
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import VehicleState

# the run's building blocks are rvhmpc.experiments.scenario's; named here for older imports
__all__ = ["START_CLEARANCE", "check_reachable", "delay_model", "make_plant", "run_landing", "start_state"]

log = logging.getLogger(__name__)


def run_landing(
    cfg: Config,
    tubes: Mapping[str, AxisTube] | None = None,
    *,
    initial_offset: NDArray[np.float64] | None = None,
    pilot: LandingPilot | None = None,
    on_step: Callable[[PilotStep, VehicleState], None] | None = None,
) -> LandingResult:
    """Simulate one landing of ``cfg`` (see the module docstring).

    Parameters
    ----------
    cfg : Config
    tubes : mapping, optional
        Pre-designed tubes; default: :func:`cached_tubes` of ``cfg``.
    initial_offset : (3,) ndarray, optional
        Overrides ``cfg.scenario.initial_offset`` [m].
    pilot : LandingPilot, optional
        A pilot built from ``cfg`` to reuse (it is reset); default: a new one.
    on_step : callable, optional
        Passed to :func:`simulate` (progress display).

    Returns
    -------
    LandingResult
    """
    tubes = dict(tubes) if tubes is not None else cached_tubes(cfg)
    run = Scenario.compose(cfg, tubes, initial_offset)
    return run.fly(run.pilot(tubes, pilot), on_step=on_step)
