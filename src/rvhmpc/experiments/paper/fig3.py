"""Fig. 3: the cost gamma N + J of every candidate horizon at every step of a landing, for several gamma.

The paper's "simple 3D system" with a constant reference: here the UAV x axis of eq. (11) (p_x, v_x,
theta; the configuration's tube and Table I weights), from rest 1.5 m from a constant, non-equilibrium
target r = (0 m, 0 m/s, 0.3) (a tilt at rest is not an equilibrium), disturbances drawn in W at random
(vertices scaled by a uniform factor, from the run's seed; every gamma sees the same sequence), until the
plan's arrival (N* = 1 executed) or ``mission.t_max``. Each step records the cost of every evaluated
horizon (inf when infeasible) and the chosen one: a larger gamma picks shorter horizons and arrives sooner.

The horizon search is the configuration's (:func:`fig3_config`: ``mpc.dN = 2``, ``mission.t_max = 4``
s), with ``mpc.gamma`` set per run from the experiment's list (:class:`Fig3Settings`). This is a single
axis, not a landing: the horizon search runs alone, without the pilot.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.paper import DEFAULT_SEED, Experiment, ExperimentRequest
from rvhmpc.experiments.paper.common import config_text, software_versions
from rvhmpc.experiments.runner import Kernel, Task, make_tasks, run_tasks, spawn_seeds
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus
from rvhmpc.tube import cached_tubes

__all__ = ["EXPERIMENT", "Fig3Cost", "Fig3Result", "Fig3Run", "Fig3Settings", "fig3_config", "run_fig3"]


@dataclass(frozen=True)
class Fig3Settings:
    """What Fig. 3 adds to its configuration (:func:`fig3_config`): the gammas, the start, the target."""

    gammas: tuple[float, ...] = (0.05, 0.5, 5.0, 50.0)
    """``mpc.gamma`` of each run."""
    x0: tuple[float, float, float] = (1.5, 0.0, 0.0)
    """Initial state (p_x [m], v_x [m/s], theta [-])."""
    target: tuple[float, float, float] = (0.0, 0.0, 0.3)
    """Constant reference r."""


def fig3_config(cfg: Config) -> Config:
    """Fig. 3's horizon search on ``cfg``: ``mpc.dN = 2``, ``mission.t_max = 4`` s, the paper's cost (no
    tube-offset weight: Fig. 3 shows the costs of eq. 6)."""
    return dataclasses.replace(
        cfg,
        mpc=dataclasses.replace(cfg.mpc, dN=2, tube_offset_weight=0.0, terminal_tilt_weight=0.0),
        mission=dataclasses.replace(cfg.mission, t_max=4.0),
    )


@dataclass(frozen=True)
class Fig3Run:
    """One landing at one gamma (a row of runs.csv)."""

    index: int
    seed: int
    gamma: float
    outcome: str
    steps: int
    arrival_time: float
    total_cost: float
    horizons: tuple[int, ...]
    error: str = ""


@dataclass(frozen=True)
class Fig3Cost:
    """The cost of one evaluated horizon at one step (inf: infeasible)."""

    gamma: float
    k: int
    N: int
    cost: float
    chosen: bool


@dataclass(frozen=True)
class Fig3Result:
    """One landing per gamma and the cost of every evaluated horizon at every step."""

    settings: Fig3Settings
    seed: int
    runs: tuple[Fig3Run, ...]
    costs: tuple[Fig3Cost, ...]
    wall_time_s: float
    versions: dict[str, str]
    config: str
    """The configuration (TOML); ``mpc.gamma`` varies per run."""


@dataclass(frozen=True)
class _Params:
    gamma: float


def _setup(shared: tuple[Config, Any, Fig3Settings]) -> tuple[Config, Any, Fig3Settings]:
    return shared


def _run(ctx: tuple[Config, Any, Fig3Settings], task: Task) -> tuple[Fig3Run, tuple[Fig3Cost, ...]]:
    cfg, tube, s = ctx
    gamma = task.params.gamma
    mpc = dataclasses.replace(cfg.mpc, gamma=gamma)
    ctl = RobustVHMPC.from_tubes({"x": tube}, mpc)
    rng = task.rng()
    Wv = tube.W.vertices()
    x = np.array(s.x0, float)
    r = np.tile(np.array(s.target, float), (mpc.N_max + 1, 1))
    costs: list[Fig3Cost] = []
    horizons: list[int] = []
    total, outcome, arrival = 0.0, "timeout", math.nan
    for k in range(math.ceil(cfg.mission.t_max / mpc.dt)):
        res = ctl.step(x, r)
        if k == 0 and res.status is StepStatus.SAFE_INPUT:
            outcome = "infeasible-start"
            break
        costs.extend(Fig3Cost(gamma, k, N, float(c), N == res.N) for N, c in sorted(res.cost.items()))
        horizons.append(res.N)
        total += res.J if math.isfinite(res.J) else 0.0
        x = tube.A @ x + tube.B @ res.u["x"] + Wv[rng.integers(len(Wv))] * rng.uniform(0.0, 1.0)
        if res.N == 1 and res.status is StepStatus.OPTIMAL:
            outcome, arrival = "arrived", (k + 1) * mpc.dt
            break
    run = Fig3Run(task.index, task.seed, gamma, outcome, len(horizons), arrival, total, tuple(horizons))
    return run, tuple(costs)


KERNEL = Kernel(setup=_setup, run=_run)


def run_fig3(req: ExperimentRequest, settings: Fig3Settings | None = None) -> Fig3Result:
    """The Fig. 3 cost maps (module docstring); ``req.runs`` is ignored (one landing per gamma)."""
    t0 = time.perf_counter()
    s = settings or Fig3Settings()
    seed = req.seed_or(DEFAULT_SEED)
    cfg = fig3_config(req.cfg)
    tube = cached_tubes(cfg)["x"]
    seeds = spawn_seeds(seed, 1) * len(s.gammas)
    tasks = make_tasks([_Params(float(g)) for g in s.gammas], seeds)
    recs = run_tasks(
        KERNEL,
        tasks,
        (cfg, tube, s),
        scheduler=req.scheduler,
        workers=req.workers,
        progress=req.progress,
        label="fig3",
    )
    runs, costs = [], []
    for t, rec in zip(tasks, recs):
        if rec.ok:
            runs.append(rec.row[0])
            costs.extend(rec.row[1])
        else:
            runs.append(
                Fig3Run(t.index, t.seed, t.params.gamma, "error", 0, math.nan, math.nan, (), rec.error)
            )
    return Fig3Result(
        settings=s,
        seed=seed,
        runs=tuple(runs),
        costs=tuple(costs),
        wall_time_s=time.perf_counter() - t0,
        versions=software_versions(),
        config=config_text(cfg),
    )


EXPERIMENT = Experiment(
    name="fig3",
    summary="Fig. 3: cost of every candidate horizon over a landing, for several gamma (UAV x axis)",
    result_type=Fig3Result,
    run=run_fig3,
)
