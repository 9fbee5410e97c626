"""Table II (Sec. V-A): the effect of dN on solve time, landing time, accuracy and total cost.

Set-up (the paper's, with our reading of what it leaves open), set on the base configuration by
:func:`table2_config` (every other field, Table I and the bounds included, is the base's):

- plant: eq. (11) discretised exactly (``scenario.plant = "linear"``), a static deck rolled 15 deg and
  pitched 30 deg (``deck.kind = "static"``, ``deck.roll_deg``, ``deck.pitch_deg``), the true deck
  motion as the prediction (``deck.use_ekf = false``), the paper's reference (the deck target at every
  stage, ``mission.descent = "none"``), no delay, no hover before the landing and no deck observation
  (``mission.hover_time = observe_time = 0``), ``mission.t_max = 5`` s; the landing is the plan's
  arrival (``touchdown.event = "arrival"``: N* = 1 executed), scored with the ``[touchdown]`` figures;
- each worker keeps one pilot per dN (:class:`~rvhmpc.experiments.paper.linear_landing.LinearLanding`),
  and a run is the landing :func:`~rvhmpc.experiments.landing.run_landing` gives for its configuration,
  computed by the fast path on that pilot's controller (``Table2Settings.simulate_all``: through
  :func:`~rvhmpc.experiments.simulate.simulate`, the same landings, about 4x slower);
- starts (the experiment's, :class:`Table2Settings`): hover, 1.0 +- 0.5 m above the target and
  1.0 +- 0.5 m away horizontally in a uniform direction, drawn from each run's seed; a start less than
  ``min_clearance`` above the tilted deck plane is redrawn (below the plane is inside the deck);
- disturbances: "bounded such that ||w_i,max|| <= 1.0". We read this as the disturbance normalised by
  its bound: every period the linear plant draws d uniformly in Box(w_max) of each axis (the tube's W,
  the hardware W of Sec. V-D, |w_1|, |w_2| <= (0, 0, 0.10), |w_3| <= (0, 0.15); their Euclidean norms
  are <= 0.15 <= 1.0, the literal reading). A 1.0 rad/s tilt-rate bound cannot be meant:
  :func:`disturbance_scale_limit` gives the largest scale of W for which the tubes exist and the 30 deg
  deck stays inside X - E, and the report prints it;
- the same starts and seeds for every dN (common random numbers), so differences between rows are the
  horizon search's alone;
- figures: solve time = wall time of one controller step (3 axes, every evaluated horizon), mean +- std
  over all steps of all runs; landing time, accuracy (position error at arrival) and total cost,
  mean +- std over the runs that arrived.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.landing import START_CLEARANCE
from rvhmpc.experiments.paper import DEFAULT_SEED, Experiment, ExperimentRequest
from rvhmpc.experiments.paper.common import (
    HORIZON_SETS,
    MeanStd,
    PaperMeanStd,
    config_text,
    dN_label,
    mean_std,
    parse_dN,
    software_versions,
)
from rvhmpc.experiments.paper.linear_landing import ArrivalRun, LinearLanding
from rvhmpc.experiments.runner import Kernel, RunRecord, Task, make_tasks, run_tasks, spawn_seeds
from rvhmpc.platform import make_deck
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube

__all__ = [
    "EXPERIMENT",
    "PAPER_TABLE2",
    "Table2Result",
    "Table2Row",
    "Table2Run",
    "Table2Settings",
    "run_table2",
    "table2_config",
]

#: Table II of the paper: dN -> (solve time [ms], landing time [s], accuracy [m], total cost [x 10^3]).
PAPER_TABLE2: dict[str, tuple[PaperMeanStd, PaperMeanStd, PaperMeanStd, PaperMeanStd]] = {
    "0": (
        PaperMeanStd(5.03, 0.10),
        PaperMeanStd(1.50, 0.00),
        PaperMeanStd(0.15, 0.03),
        PaperMeanStd(14.97, 9.9),
    ),
    "1": (
        PaperMeanStd(15.10, 1.09),
        PaperMeanStd(1.72, 0.20),
        PaperMeanStd(0.14, 0.04),
        PaperMeanStd(14.38, 8.7),
    ),
    "2": (
        PaperMeanStd(23.18, 1.30),
        PaperMeanStd(1.72, 0.21),
        PaperMeanStd(0.14, 0.04),
        PaperMeanStd(14.37, 8.7),
    ),
    "4": (
        PaperMeanStd(38.97, 1.78),
        PaperMeanStd(1.71, 0.21),
        PaperMeanStd(0.14, 0.04),
        PaperMeanStd(14.36, 8.8),
    ),
    "10": (
        PaperMeanStd(80.86, 2.43),
        PaperMeanStd(1.71, 0.22),
        PaperMeanStd(0.14, 0.04),
        PaperMeanStd(14.35, 8.8),
    ),
    "all": (
        PaperMeanStd(146.9, 2.4),
        PaperMeanStd(1.71, 0.22),
        PaperMeanStd(0.14, 0.04),
        PaperMeanStd(14.35, 8.8),
    ),
}


@dataclass(frozen=True)
class Table2Settings:
    """What Table II adds to its configuration (:func:`table2_config`): the runs and the starts."""

    runs: int = 1000
    """Runs per dN."""
    dNs: tuple[str, ...] = tuple(dN_label(d) for d in HORIZON_SETS)
    """Horizon search widths ("all" = every horizon)."""
    height: tuple[float, float] = (0.5, 1.5)
    """Start height above the target [m]."""
    lateral: tuple[float, float] = (0.5, 1.5)
    """Horizontal distance of the start from the target [m]."""
    min_clearance: float = 0.3
    """Starts closer than this to the tilted deck plane (or below it) are redrawn [m]."""
    simulate_all: bool = False
    """Run every landing through :func:`~rvhmpc.experiments.simulate.simulate` instead of the fast path
    (the same landings, about 4x slower: for checks and the benchmark)."""


def table2_config(cfg: Config) -> Config:
    """The Sec. V-A scenario on ``cfg`` (module docstring): linear plant, static 15/30 deg deck, arrival,
    and the paper's own problem (no tube-offset weight, the reference fixed on the deck)."""
    R = dataclasses.replace
    return R(
        cfg,
        deck=R(
            cfg.deck,
            kind="static",
            roll_deg=15.0,
            pitch_deg=30.0,
            phase=0.0,
            amplitude_scale=1.0,
            use_ekf=False,
        ),
        scenario=R(cfg.scenario, plant="linear", delay="none"),
        touchdown=R(cfg.touchdown, event="arrival"),
        mission=R(cfg.mission, descent="none", t_max=5.0, hover_time=0.0, observe_time=0.0),
        control=R(cfg.control, delay_compensation=0.0),
        # the paper's problem (Sec. III); ours: docs/parameters.md
        mpc=R(cfg.mpc, tube_offset_weight=0.0, terminal_tilt_weight=0.0),
    )


@dataclass(frozen=True)
class Table2Params:
    """A task's parameters: its horizon search width and its start [m] from the deck centre."""

    dN: str
    offset: tuple[float, float, float]


@dataclass(frozen=True)
class Table2Run:
    """One run (a row of runs.csv)."""

    index: int
    seed: int
    dN: str
    start_x: float
    start_y: float
    start_z: float
    outcome: str
    success: bool
    landing_time: float
    position_error: float
    total_cost: float
    first_horizon: int
    steps: int
    fallback_steps: int
    mean_horizons_solved: float
    solve_ms_mean: float
    solve_ms_std: float
    solve_ms_max: float
    error: str = ""


@dataclass(frozen=True)
class Table2Row:
    """One row of Table II, ours beside the paper's."""

    dN: str
    runs: int
    arrived: int
    errors: int
    solve_ms: MeanStd
    landing_time: MeanStd
    accuracy: MeanStd
    total_cost_k: MeanStd
    paper_solve_ms: PaperMeanStd
    paper_landing_time: PaperMeanStd
    paper_accuracy: PaperMeanStd
    paper_total_cost_k: PaperMeanStd
    solve_ms_median: float = math.nan
    """Median step solve time over every step [ms] (robust to a stalled worker, unlike the mean)."""
    solve_ms_p99: float = math.nan
    """99th percentile of the step solve time [ms]."""


@dataclass(frozen=True)
class Table2Result:
    """Table II: the rows, every run, the set-up."""

    settings: Table2Settings
    seed: int
    rows: tuple[Table2Row, ...]
    runs: tuple[Table2Run, ...]
    disturbance_scale_limit: float
    """Largest multiple of W for which the tubes exist and the deck tilt fits in X - E."""
    wall_time_s: float
    versions: dict[str, str]
    config: str
    """The configuration of the runs (TOML, every field; ``mpc.dN`` and ``scenario.seed`` vary per run)."""


def deck_normal(cfg: Config) -> np.ndarray:
    """(3,) unit normal of the deck of ``cfg`` at t = 0 (the static deck's, for Table II)."""
    return np.asarray(make_deck(cfg).state(0.0).normal, float)


def start_offset(
    rng: np.random.Generator, s: Table2Settings, n: np.ndarray, feet: np.ndarray | None = None
) -> tuple[float, float, float]:
    """A Sec. V-A start drawn from ``rng``, redrawn while the centre of mass is within ``min_clearance``
    of the deck plane of unit normal ``n`` (through the deck centre), or a foot (``feet``, (k, 3) body
    points of the level vehicle [m]) within :data:`~rvhmpc.experiments.landing.START_CLEARANCE` of it."""
    low = np.zeros(1) if feet is None else np.asarray(feet, float) @ n
    while True:
        dist, ang, h = rng.uniform(*s.lateral), rng.uniform(0.0, 2.0 * math.pi), rng.uniform(*s.height)
        off = np.array([dist * math.cos(ang), dist * math.sin(ang), h])
        if float(n @ off) >= s.min_clearance and float(n @ off + low.min()) >= START_CLEARANCE:
            return float(off[0]), float(off[1]), float(off[2])


def disturbance_scale_limit(tubes: Mapping[str, AxisTube], tilt_ref: tuple[float, float]) -> float:
    """Largest scale s of every ``w_max`` for which the tubes exist and the reference tilt fits X - E.

    The tube design is homogeneous in W (the invariant ellipsoid, its normals and the one-step LP all
    scale: W -> s W gives E -> s E), so from the tubes at s = 1 the limit is the smallest of
    x_max_i / e_i (X - E non-empty), (x_max_tilt - |tilt_ref|) / e_tilt (the deck's tilt reachable) and
    u_max / (K E) (U - K E non-empty) over the axes.

    Parameters
    ----------
    tubes : mapping of str -> AxisTube
        The tubes at the configured disturbance bound.
    tilt_ref : (theta_ref, phi_ref)  [-]
        The deck's tilt states (n_x / n_z, -n_y / n_z) the x and y axes must reach.
    """
    limits = []
    for a, t in tubes.items():
        _, e_hi = t.E_bounds()
        _, ke_hi = t.KE_bounds()
        need = np.zeros(t.n)
        if a in ("x", "y"):
            need[2] = abs(tilt_ref[0 if a == "x" else 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            limits += [float(v) for v in (t.x_max - need) / e_hi if np.isfinite(v)]
            limits += [float(v) for v in t.u_max / ke_hi if np.isfinite(v)]
    return min(limits) if limits else math.inf


def _setup(shared: tuple[Config, Mapping[str, AxisTube], bool]) -> LinearLanding:
    cfg, tubes, simulate_all = shared
    sim = LinearLanding(cfg, tubes)
    sim.controller_only = sim.controller_only and not simulate_all
    return sim


def run_row(task: Task, res: ArrivalRun) -> Table2Run:
    """The row of ``task`` from its landing."""
    p: Table2Params = task.params
    st = np.asarray(res.solve_times) * 1e3
    td = res.touchdown
    return Table2Run(
        index=task.index,
        seed=task.seed,
        dN=p.dN,
        start_x=p.offset[0],
        start_y=p.offset[1],
        start_z=p.offset[2],
        outcome=res.outcome.value,
        success=res.success,
        landing_time=td.time if td else math.nan,
        position_error=td.position_error if td else math.nan,
        total_cost=res.total_cost,
        first_horizon=res.horizons[0] if res.horizons else 0,
        steps=len(res.horizons),
        fallback_steps=sum(s != "optimal" for s in res.statuses),
        mean_horizons_solved=float(np.mean(res.evaluated)) if res.evaluated else math.nan,
        solve_ms_mean=float(st.mean()) if st.size else math.nan,
        solve_ms_std=float(st.std()) if st.size else math.nan,
        solve_ms_max=float(st.max()) if st.size else math.nan,
    )


def _run(sim: LinearLanding, task: Task) -> tuple[Table2Run, tuple[float, ...]]:
    p: Table2Params = task.params
    res = sim.run_fast(task.seed, np.array(p.offset), parse_dN(p.dN))
    return run_row(task, res), tuple(1e3 * t for t in res.solve_times)


KERNEL = Kernel(setup=_setup, run=_run)


def _error_run(task: Task, rec: RunRecord) -> Table2Run:
    p: Table2Params = task.params
    nan = math.nan
    return Table2Run(
        task.index,
        task.seed,
        p.dN,
        *p.offset,
        "error",
        False,
        nan,
        nan,
        nan,
        0,
        0,
        0,
        nan,
        nan,
        nan,
        nan,
        rec.error,
    )


def pooled_solve_ms(runs: list[Table2Run]) -> MeanStd:
    """Mean +- std of the step solve time over every step of ``runs`` (pooled from per-run moments)."""
    ok = [r for r in runs if r.steps and math.isfinite(r.solve_ms_mean)]
    n = sum(r.steps for r in ok)
    if n == 0:
        return MeanStd(math.nan, math.nan, 0)
    mean = sum(r.steps * r.solve_ms_mean for r in ok) / n
    second = sum(r.steps * (r.solve_ms_std**2 + r.solve_ms_mean**2) for r in ok) / n
    return MeanStd(mean, math.sqrt(max(second - mean**2, 0.0)), n)


def summarize(
    runs: tuple[Table2Run, ...], dNs: tuple[str, ...], step_ms: dict[str, list[float]] | None = None
) -> tuple[Table2Row, ...]:
    """The Table II rows of ``runs``; ``step_ms`` (every step's solve time per dN) adds the percentiles."""
    rows = []
    for d in dNs:
        steps = np.asarray((step_ms or {}).get(d, []), float)
        sel = [r for r in runs if r.dN == d]
        arrived = [r for r in sel if math.isfinite(r.landing_time)]
        paper = PAPER_TABLE2.get(d, (PaperMeanStd(None, None),) * 4)
        rows.append(
            Table2Row(
                dN=d,
                runs=len(sel),
                arrived=len(arrived),
                errors=sum(r.outcome == "error" for r in sel),
                solve_ms=pooled_solve_ms(sel),
                landing_time=mean_std([r.landing_time for r in arrived]),
                accuracy=mean_std([r.position_error for r in arrived]),
                total_cost_k=mean_std([r.total_cost / 1e3 for r in arrived]),
                paper_solve_ms=paper[0],
                paper_landing_time=paper[1],
                paper_accuracy=paper[2],
                paper_total_cost_k=paper[3],
                solve_ms_median=float(np.median(steps)) if steps.size else math.nan,
                solve_ms_p99=float(np.percentile(steps, 99)) if steps.size else math.nan,
            )
        )
    return tuple(rows)


def run_table2(req: ExperimentRequest, settings: Table2Settings | None = None) -> Table2Result:
    """Run the Table II campaign (module docstring); ``req.runs`` overrides ``settings.runs``."""
    t0 = time.perf_counter()
    s = settings or Table2Settings()
    s = dataclasses.replace(s, runs=req.n_runs(s.runs))
    for d in s.dNs:
        parse_dN(d)
    seed = req.seed_or(DEFAULT_SEED)
    cfg = table2_config(req.cfg)
    tubes = cached_tubes(cfg)
    seeds = spawn_seeds(seed, s.runs)
    n = deck_normal(cfg)
    starts = [start_offset(np.random.default_rng(sd), s, n, cfg.vehicle.foot_points) for sd in seeds]
    params = [Table2Params(d, off) for d in s.dNs for off in starts]
    tasks = make_tasks(params, seeds * len(s.dNs))
    recs = run_tasks(
        KERNEL,
        tasks,
        (cfg, tubes, s.simulate_all),
        scheduler=req.scheduler,
        workers=req.workers,
        progress=req.progress,
        label="table2",
    )
    runs = tuple(r.row[0] if r.ok else _error_run(t, r) for t, r in zip(tasks, recs))
    step_ms: dict[str, list[float]] = {}
    for t, r in zip(tasks, recs):
        if r.ok:
            step_ms.setdefault(t.params.dN, []).extend(r.row[1])
    tilt_ref = (float(n[0] / n[2]), float(-n[1] / n[2]))  # the deck's tilt states theta, phi
    return Table2Result(
        settings=s,
        seed=seed,
        rows=summarize(runs, s.dNs, step_ms),
        runs=runs,
        disturbance_scale_limit=disturbance_scale_limit(tubes, tilt_ref),
        wall_time_s=time.perf_counter() - t0,
        versions=software_versions(),
        config=config_text(cfg),
    )


EXPERIMENT = Experiment(
    name="table2",
    summary="Table II: dN vs solve time, landing time, accuracy and total cost (linear plant, static deck)",
    result_type=Table2Result,
    run=run_table2,
)
