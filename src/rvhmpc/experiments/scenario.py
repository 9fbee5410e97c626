"""One landing run composed from the configuration: the one place that builds a simulated run.

:meth:`Scenario.compose` draws the run's random streams from ``scenario.seed`` (:func:`run_streams`: the
plant's disturbances, the deck's phase, the wind), builds the deck motion and refuses one the tubes cannot
reach (:func:`check_reachable`), the seeded deck sensor (:func:`deck_sensor`), the start
(:func:`start_state`), the wind and the plant (:func:`make_plant`); :meth:`Scenario.fly` lands a pilot in
it (:func:`~rvhmpc.experiments.simulate.simulate`, with ``scenario.delay`` and the gust started at the
commit). :func:`~rvhmpc.experiments.landing.run_landing`, the fault table
(:func:`~rvhmpc.experiments.faults.run_fault`) and the paper's linear runs
(:class:`~rvhmpc.experiments.paper.linear_landing.LinearLanding`) compose their runs here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.simulate import simulate
from rvhmpc.mission import LandingPilot, LandingResult, PilotStep
from rvhmpc.mission.schedule import Schedule
from rvhmpc.plants import LinearPlant, Plant, UniformBoxDisturbance, WindField
from rvhmpc.plants.state_estimate import StateEstimate
from rvhmpc.platform import DeckMotion, make_deck, motion_bounds
from rvhmpc.platform.sensing import DeckSensor, make_deck_sensor
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import VehicleState

__all__ = [
    "START_CLEARANCE",
    "RunStreams",
    "Scenario",
    "check_reachable",
    "deck_sensor",
    "delay_model",
    "make_plant",
    "run_streams",
    "seen_through",
    "start_state",
]


@dataclass(frozen=True)
class RunStreams:
    """The independent random streams of one run, spawned from ``scenario.seed``."""

    plant: np.random.Generator
    """The linear plant's disturbances."""
    deck: np.random.Generator
    """The deck's random phase."""
    wind: np.random.Generator
    """The wind's gust and turbulence."""
    state: np.random.Generator
    """The noise of the state the controller sees (``[state_estimate]``)."""


def run_streams(cfg: Config) -> RunStreams:
    """The run's streams: ``SeedSequence(scenario.seed).spawn(4)`` as (plant, deck, wind, state); the first
    three are those of ``spawn(3)``, so adding the state stream changed no earlier run."""
    seeds = np.random.SeedSequence(cfg.scenario.seed).spawn(4)
    plant, deck, wind, state = (np.random.default_rng(s) for s in seeds)
    return RunStreams(plant, deck, wind, state)


def deck_sensor(cfg: Config, deck: DeckMotion):
    """The deck sensor of the run, seeded by ``scenario.seed``: motion capture (``deck.noise_position``,
    ``deck.noise_angle``) or the onboard camera (``deck.sensor = "camera"``, :func:`make_deck_sensor`)."""
    return make_deck_sensor(cfg, deck, np.random.default_rng(cfg.scenario.seed))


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
    t = 0, with the deck's heading, at time -``mission.hover_time`` (the start of the schedule's hold).

    Raises
    ------
    ConfigError
        When the start is below or inside the deck: a foot within ``START_CLEARANCE`` of the deck plane
        over the deck surface (or below the plane there) at the start time.
    """
    offset = np.asarray(cfg.scenario.initial_offset if initial_offset is None else initial_offset, float)
    d0 = deck.state(0.0)
    t0 = Schedule.from_config(cfg.mission).start_time(cfg.mpc.dt)
    start = VehicleState.hover(np.asarray(d0.position) + offset, yaw=float(d0.euler[2]), t=t0)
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
    cfg: Config,
    start: VehicleState,
    rng: np.random.Generator,
    wind: WindField | None = None,
    w_scale: float = 1.0,
    tubes: Mapping[str, AxisTube] | None = None,
) -> Plant:
    """The plant of ``scenario.plant``, from ``cfg.vehicle``.

    "linear": eq. (11) with disturbance rates drawn uniformly from Box(w_scale w_max) of every axis,
    once per period (``rng``; ``w_scale`` > 1: a disturbance beyond the design's, a fault), w_max the W
    of the tubes flown (``tubes``: a tube file's W from data included) or, without ``tubes``,
    ``tube.disturbance_scale`` x ``axes.*.w_max``; "rotorpy": the X500 of ``cfg.vehicle`` in ``wind``.
    """
    if cfg.scenario.plant == "linear":
        if tubes is not None:
            bounds = [w_scale * np.asarray(tubes[a].W.w_max, float) for a in ("x", "y", "z")]
        else:
            scale = w_scale * cfg.tube.disturbance_scale
            bounds = [scale * np.asarray(cfg.axes[a].w_max, float) for a in ("x", "y", "z")]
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


def seen_through(
    estimate: Callable[[float, VehicleState], VehicleState | None] | None,
    fault: Callable[[float, VehicleState], VehicleState | None] | None,
) -> Callable[[float, VehicleState], VehicleState | None] | None:
    """The state the pilot sees: the true state through ``estimate`` (``[state_estimate]``: noise,
    latency), then through ``fault`` (a fault of the state stream: a dropout returns None); either may
    be None (left out). The estimate sees every true state, so its latency buffer does not depend on
    the fault."""
    if estimate is None or fault is None:
        return estimate if fault is None else fault

    def sense(t: float, state: VehicleState) -> VehicleState | None:
        seen = estimate(t, state)
        return None if seen is None else fault(t, seen)

    return sense


@dataclass(frozen=True, eq=False)
class Scenario:
    """One simulated run of ``cfg`` (module docstring); :meth:`compose` builds it.

    Attributes
    ----------
    cfg : Config
    deck : DeckMotion
        The true deck motion.
    sensor : DeckSensor
    start : VehicleState
        The initial hover (at the start of the schedule's hold).
    wind : WindField
    plant : Plant
        At ``start``.
    state_estimate : StateEstimate or None
        What the pilot sees of the vehicle state (``[state_estimate]``); None: the exact state.
    """

    cfg: Config
    deck: DeckMotion
    sensor: DeckSensor
    start: VehicleState
    wind: WindField
    plant: Plant
    state_estimate: StateEstimate | None = None

    @classmethod
    def compose(
        cls,
        cfg: Config,
        tubes: Mapping[str, AxisTube],
        initial_offset: NDArray[np.float64] | None = None,
        *,
        w_scale: float = 1.0,
    ) -> Scenario:
        """The run of ``cfg`` from ``initial_offset`` [m] (default ``scenario.initial_offset``);
        ``w_scale``: the linear plant's disturbance bound in units of the design's (:func:`make_plant`).

        Raises
        ------
        ConfigError
            An unreachable deck (:func:`check_reachable`) or a start inside the deck (:func:`start_state`).
        """
        streams = run_streams(cfg)
        deck = make_deck(cfg, streams.deck)
        check_reachable(cfg, tubes, deck)
        sensor = deck_sensor(cfg, deck)
        start = start_state(cfg, deck, initial_offset)
        wind = WindField(cfg.wind, streams.wind)
        plant = make_plant(cfg, start, streams.plant, wind, w_scale, tubes)
        return cls(cfg, deck, sensor, start, wind, plant, StateEstimate.from_config(cfg, streams.state))

    def pilot(self, tubes: Mapping[str, AxisTube], pilot: LandingPilot | None = None) -> LandingPilot:
        """A pilot for the run: ``pilot`` reset to its deck, or a new one of ``cfg``."""
        if pilot is None:
            return LandingPilot.from_config(self.cfg, tubes, self.deck)
        pilot.reset(self.deck)
        return pilot

    def fly(
        self,
        pilot: LandingPilot,
        *,
        on_step: Callable[[PilotStep, VehicleState], None] | None = None,
        state_sensor: Callable[[float, VehicleState], VehicleState | None] | None = None,
        sensor=None,
    ) -> LandingResult:
        """Land ``pilot`` in the run (:func:`~rvhmpc.experiments.simulate.simulate`: ``scenario.delay``,
        the gust started at the first commit); ``sensor``: another deck source than :attr:`sensor` (e.g. a
        faulty one); ``on_step``: as :func:`simulate`'s; ``state_sensor``: a fault of the state stream (e.g.
        a dropout) applied to the state the pilot sees through :attr:`state_estimate` (composed with it,
        not replacing it: :func:`seen_through`). A camera sensor's per-frame records are kept in the result's
        ``deck_samples``."""
        source = self.sensor if sensor is None else sensor
        res = simulate(
            pilot,
            self.plant,
            self.deck,
            source,
            delay=delay_model(self.cfg),
            on_step=on_step,
            on_commit=self.wind.start_gust,
            state_sensor=seen_through(self.state_estimate, state_sensor),
        )
        samples = getattr(source, "samples", None)  # a camera's per-frame pose errors
        return dataclasses.replace(res, deck_samples=tuple(samples)) if samples else res
