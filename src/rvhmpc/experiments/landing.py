"""One landing, composed from the configuration: ``run_landing(cfg) -> LandingResult``.

config -> tubes (cached) -> :class:`~rvhmpc.mission.LandingPilot` -> plant (linear or RotorPy, from
``cfg.vehicle`` with the departures of ``cfg.plant``) -> :func:`~rvhmpc.experiments.simulate.simulate`,
the pilot seeing the vehicle state through ``cfg.state_estimate``
(:class:`~rvhmpc.plants.state_estimate.StateEstimate`). The vehicle starts hovering at
``scenario.initial_offset`` from the deck centre at t = 0, with the deck's heading, and holds that point
for ``scenario.hover_time`` before the landing is engaged at t = 0.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.simulate import simulate
from rvhmpc.mission import LandingPilot, LandingResult, PilotStep
from rvhmpc.plants import LinearPlant, Plant, UniformBoxDisturbance, WindField
from rvhmpc.plants.state_estimate import StateEstimate
from rvhmpc.platform import DeckMotion, make_deck, motion_bounds
from rvhmpc.platform.sensing import make_deck_sensor
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import VehicleState

__all__ = ["START_CLEARANCE", "check_reachable", "delay_model", "make_plant", "run_landing", "start_state"]

log = logging.getLogger(__name__)


def check_reachable(cfg: Config, tubes: Mapping[str, AxisTube], deck: DeckMotion) -> None:
    """Refuse a deck whose touchdown state lies outside what the tightened sets allow.

    The reference tilt equals the deck's tilt and the reference velocity is the deck velocity plus the
    landing speed; both must fit in X - E (with the tube around it) for a landing to be possible.

    Raises
    ------
    ConfigError
        Naming the deck field and the bound it violates.
    """
    mb = motion_bounds(deck, horizon=60.0, dt=0.02)
    tilt = {"x": mb.max_abs_euler[1], "y": mb.max_abs_euler[0]}
    names = {"x": "pitch", "y": "roll"}
    for a in ("x", "y"):
        lim = float(tubes[a].z_hi[2])
        if tilt[a] > lim:
            raise ConfigError(
                f"deck.amplitude_scale: the deck {names[a]} reaches {math.degrees(tilt[a]):.1f} deg, beyond "
                "the "
                f"reachable tilt {math.degrees(lim):.1f} deg (axes.{a}.x_max[2] minus the tube); the landing "
                "target is unreachable: reduce the deck amplitude or raise the tilt bound"
            )
    speed = mb.max_speed + abs(cfg.mpc.v_z_land)
    for i, a in enumerate(("x", "y", "z")):
        lim = float(tubes[a].z_hi[1])
        if speed[i] > lim:
            raise ConfigError(
                f"deck.amplitude_scale: the deck moves at up to {speed[i]:.2f} m/s along {a} (with the "
                "landing "
                f"speed), beyond the reachable {lim:.2f} m/s (axes.{a}.x_max[1] minus the tube); reduce the "
                "deck amplitude or raise the velocity bound"
            )


#: Smallest clearance of the feet above the deck plane at the start [m].
START_CLEARANCE = 0.05


def start_state(
    cfg: Config, deck: DeckMotion, initial_offset: NDArray[np.float64] | None = None
) -> VehicleState:
    """The initial hover: ``initial_offset`` (default ``scenario.initial_offset``) from the deck centre at
    t = 0, with the deck's heading, at time -``scenario.hover_time``.

    Raises
    ------
    ConfigError
        When the start is below or inside the deck: a foot within ``START_CLEARANCE`` of the deck plane
        over the deck surface (or below the plane there) at the start time.
    """
    offset = np.asarray(cfg.scenario.initial_offset if initial_offset is None else initial_offset, float)
    d0 = deck.state(0.0)
    n_hold = int(round(cfg.scenario.hover_time / cfg.mpc.dt))
    start = VehicleState.hover(
        np.asarray(d0.position) + offset, yaw=float(d0.euler[2]), t=-n_hold * cfg.mpc.dt
    )
    ds = deck.state(start.t)
    feet = start.position + cfg.vehicle.foot_points @ start.rotation.T
    rel = feet - np.asarray(ds.position)
    clearance = rel @ ds.normal
    over = np.all(np.abs((rel @ ds.rotation)[:, :2]) <= 0.5 * np.asarray(cfg.deck.size) + 0.5, axis=1)
    if np.any(over & (clearance < START_CLEARANCE)):
        raise ConfigError(
            f"scenario.initial_offset: the start {offset.tolist()} m is below or inside the deck (a foot "
            f"{float(clearance.min()):.2f} m from the deck plane at t = {start.t:.2f} s); start at least "
            f"{START_CLEARANCE} m above the deck surface"
        )
    return start


def make_plant(
    cfg: Config, start: VehicleState, rng: np.random.Generator, wind: WindField | None = None
) -> Plant:
    """The plant of ``scenario.plant``, from ``cfg.vehicle``.

    "linear": eq. (11) with disturbance rates drawn uniformly from Box(w_max * tube.disturbance_scale) of
    every axis, once per period (``rng``); "rotorpy": the X500 of ``cfg.vehicle`` in ``wind``.
    """
    if cfg.scenario.plant == "linear":
        bounds = [cfg.tube.disturbance_scale * np.asarray(cfg.axes[a].w_max, float) for a in ("x", "y", "z")]
        return LinearPlant.from_config(
            cfg, disturbance=UniformBoxDisturbance(bounds, rng), initial_state=start
        )
    from rvhmpc.plants import RotorPyPlant

    calm = wind is None or wind.calm
    return RotorPyPlant.from_config(
        cfg, wind=None if calm else wind, seed=cfg.scenario.seed, initial_state=start
    )


def delay_model(cfg: Config) -> Callable[[float], float] | None:
    """``scenario.delay`` as a function of the measured solve time: None, the solve time, or a constant."""
    d = cfg.scenario.delay
    if d == "none":
        return None
    if d == "measured":
        return lambda solve_time: solve_time
    fixed = float(d)
    return lambda _solve_time: fixed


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
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(cfg.scenario.seed).spawn(4)]
    deck = make_deck(cfg, streams[1])
    check_reachable(cfg, tubes, deck)
    sensor = make_deck_sensor(cfg, deck, np.random.default_rng(cfg.scenario.seed))
    start = start_state(cfg, deck, initial_offset)
    wind = WindField(cfg.wind, streams[2])
    plant = make_plant(cfg, start, streams[0], wind)
    if pilot is None:
        pilot = LandingPilot.from_config(cfg, tubes, deck)
    else:
        pilot.reset(deck)
    res = simulate(
        pilot,
        plant,
        deck,
        sensor,
        delay=delay_model(cfg),
        on_step=on_step,
        on_commit=wind.start_gust,
        state_sensor=StateEstimate.from_config(cfg, streams[3]),
    )
    samples = getattr(sensor, "samples", None)  # a camera's per-frame pose errors
    return dataclasses.replace(res, deck_samples=tuple(samples)) if samples else res
