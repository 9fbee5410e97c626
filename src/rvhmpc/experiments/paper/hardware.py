"""The hardware case (Sec. V-D) in simulation: the Stewart platform, pure pitch 15 deg with a 7 s period.

The paper flies a Holybro X500 by hand to a feasible hover 0.75-1.4 m above the pitching platform and
then enables the controller. Here (:func:`hardware_config` on the base configuration): RotorPy X500
(``scenario.plant = "rotorpy"``), the Stewart deck (``deck.kind = "stewart_pitch"``,
``deck.stewart_pitch_deg = 15``, ``deck.stewart_period = 7``) predicted by the deck EKF, the measured
solve time as the computation delay (``scenario.delay = "measured"``), touchdown at the first foot
contact; the controller is the base configuration's (Table I: dN = 1). The experiment's own settings
(:class:`HardwareSettings`): starts drawn uniformly with height in [0.75, 1.4] m and lateral offsets in
[-1, 1] m on x and y (issue 9's hardware starts). The paper reports trajectories, not a table; the
report gives the success rate and the touchdown figures.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.paper import DEFAULT_SEED, Experiment, ExperimentRequest
from rvhmpc.experiments.paper.common import MeanStd, config_text, dN_label, mean_std, software_versions
from rvhmpc.experiments.paper.rotorpy_runs import KERNEL, LandingParams, LandingRun, rows_of
from rvhmpc.experiments.runner import make_tasks, run_tasks, spawn_seeds
from rvhmpc.tube import cached_tubes

__all__ = ["EXPERIMENT", "HardwareResult", "HardwareSettings", "hardware_config", "run_hardware"]


@dataclass(frozen=True)
class HardwareSettings:
    """What the hardware case adds to its configuration (:func:`hardware_config`): runs and starts."""

    runs: int = 20
    height: tuple[float, float] = (0.75, 1.4)
    """Start height above the deck centre [m]."""
    lateral: float = 1.0
    """Half-width of the lateral start range on x and y [m]."""
    initial_tube_scale: float = 1.0
    """Diagnostic: the initial constraint uses this multiple of E (:func:`rotorpy_runs.initial_tube`)."""


@dataclass(frozen=True)
class HardwareResult:
    """The Stewart-platform landings: every run, the success rate and the touchdown figures of the
    successful runs."""

    settings: HardwareSettings
    seed: int
    runs: tuple[LandingRun, ...]
    success_rate: float
    landing_time: MeanStd
    accuracy: MeanStd
    normal_speed: MeanStd
    attitude_error_deg: MeanStd
    outcomes: dict[str, int]
    wall_time_s: float
    versions: dict[str, str]
    config: str
    """The configuration of the runs (TOML; the seed varies per run)."""


def hardware_config(cfg: Config) -> Config:
    """The Sec. V-D scenario on ``cfg`` (module docstring): RotorPy, Stewart deck, EKF, measured delay."""
    R = dataclasses.replace
    return R(
        cfg,
        deck=R(cfg.deck, kind="stewart_pitch", stewart_pitch_deg=15.0, stewart_period=7.0, use_ekf=True),
        scenario=R(cfg.scenario, plant="rotorpy", delay="measured"),
        touchdown=R(cfg.touchdown, event="contact"),
    )


def hardware_start(seed: int, s: HardwareSettings) -> tuple[float, float, float]:
    """A start of the hardware case drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-s.lateral, s.lateral, 2)
    return float(x), float(y), float(rng.uniform(*s.height))


def run_hardware(
    req: ExperimentRequest, settings: HardwareSettings | None = None, *, config: Config | None = None
) -> HardwareResult:
    """Run the Stewart-platform campaign (module docstring).

    Parameters
    ----------
    req : ExperimentRequest
    settings : HardwareSettings, optional
    config : Config, optional
        The configuration of the runs as it is (default: :func:`hardware_config` of ``req.cfg``), e.g. with
        a fixed delay instead of the measured one.
    """
    t0 = time.perf_counter()
    s = settings or HardwareSettings()
    s = dataclasses.replace(s, runs=req.n_runs(s.runs))
    seed = req.seed_or(DEFAULT_SEED)
    cfg = hardware_config(req.cfg) if config is None else config
    tubes = cached_tubes(cfg)
    seeds = spawn_seeds(seed, s.runs)
    dN = dN_label(cfg.mpc.dN)
    params = [LandingParams("stewart", dN, cfg.scenario.delay, hardware_start(sd, s)) for sd in seeds]
    tasks = make_tasks(params, seeds)
    recs = run_tasks(
        KERNEL,
        tasks,
        (cfg, tubes, s.initial_tube_scale),
        scheduler=req.scheduler,
        workers=req.workers,
        progress=req.progress,
        label="hardware",
    )
    runs = rows_of(tasks, recs)
    ok = [r for r in runs if r.success]
    outcomes: dict[str, int] = {}
    for r in runs:
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
    return HardwareResult(
        settings=s,
        seed=seed,
        runs=runs,
        success_rate=len(ok) / len(runs),
        landing_time=mean_std([r.landing_time for r in ok]),
        accuracy=mean_std([r.position_error for r in ok]),
        normal_speed=mean_std([abs(r.normal_speed) for r in ok]),
        attitude_error_deg=mean_std([r.attitude_error_deg for r in ok]),
        outcomes=outcomes,
        wall_time_s=time.perf_counter() - t0,
        versions=software_versions(),
        config=config_text(cfg),
    )


EXPERIMENT = Experiment(
    name="hardware",
    summary="Sec. V-D: the Stewart platform (pitch 15 deg, 7 s) from 0.75-1.4 m above, RotorPy",
    result_type=HardwareResult,
    run=run_hardware,
)
