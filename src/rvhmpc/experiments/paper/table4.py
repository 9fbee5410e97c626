"""Table IV (Sec. V-C): success rate, landing time, accuracy and total cost against dN with delays, for
the paper's controller and ours side by side.

Set-up (:func:`table4_config` on the base configuration): RotorPy X500 (our Gazebo stand-in,
``scenario.plant = "rotorpy"``), the Table III deck motion (``deck.kind = "table_iii"``) predicted by the
deck EKF (``deck.use_ekf``), touchdown at the first foot contact (``touchdown.event = "contact"``), the
vehicle hovering for ``mission.hover_time`` before the landing is enabled. The experiment's own settings
(:class:`Table4Settings`): the methods (``methods``: "paper" = every departure of
:mod:`rvhmpc.config.method` off, "rvhmpc" = the packaged default, each set on the base configuration by
:func:`~rvhmpc.experiments.paper.common.with_method`; ``--method`` runs one alone), starts drawn
uniformly from Table III (x in [2.5, 3.0] m, y in [-1.0, 0.0] m, 2.5 m above the deck centre), dN in
{0, 1, 2, 4, 10, all}, about 25 runs each, the same starts and seeds for every method and dN, and the
delay models (``group``, each setting ``scenario.delay``):

- "measured": each command takes effect after the step's measured solve time (our solver, this
  machine) and the previous command holds until then;
- "pi5": the paper's Raspberry Pi 5 solve times of Table II (5.03 ms for dN = 0 ... 146.9 ms for all)
  as fixed delays. The paper does not say on which computer its Gazebo runs of Table IV solved the
  problem; these are the delays of its only timed computer, not a condition the paper states.

Figures over the runs that landed within every ``[touchdown]`` tolerance (the paper prints "---" for
"All", where no run landed); success rate over all runs. The total cost is the sum over the landing's
steps of the optimal cost J* of eq. (7) (the sum of Table II); the cost per step divides it by the steps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rvhmpc.config import Config
from rvhmpc.config.method import METHODS, method_name
from rvhmpc.experiments.campaign import TABLE_III_X, TABLE_III_Y, TABLE_III_Z
from rvhmpc.experiments.paper import DEFAULT_SEED, Experiment, ExperimentRequest
from rvhmpc.experiments.paper.common import (
    HORIZON_SETS,
    MeanStd,
    PaperMeanStd,
    completed_config,
    config_text,
    dN_label,
    mean_std,
    parse_dN,
    software_versions,
    with_method,
)
from rvhmpc.experiments.paper.rotorpy_runs import (
    KERNEL,
    LandingParams,
    LandingRun,
    LandingTrace,
    rows_of,
    trace_landing,
)
from rvhmpc.experiments.paper.table2 import PAPER_TABLE2
from rvhmpc.experiments.runner import make_tasks, run_tasks, spawn_seeds
from rvhmpc.tube import cached_tubes

__all__ = [
    "EXPERIMENT",
    "PAPER_TABLE4",
    "Table4Result",
    "Table4Row",
    "Table4Settings",
    "merge_table4",
    "run_table4",
    "table4_config",
    "table_iii_start",
]

#: Table IV: dN -> (success rate, landing time [s], accuracy [m], total cost).
PAPER_TABLE4: dict[str, tuple[float, PaperMeanStd, PaperMeanStd, PaperMeanStd]] = {
    "0": (0.929, PaperMeanStd(2.00, 0.66), PaperMeanStd(0.17, 0.01), PaperMeanStd(96.3, 27.9)),
    "1": (0.708, PaperMeanStd(2.20, 1.24), PaperMeanStd(0.16, 0.00), PaperMeanStd(110.4, 74.2)),
    "2": (0.720, PaperMeanStd(1.76, 0.84), PaperMeanStd(0.17, 0.00), PaperMeanStd(88.7, 17.5)),
    "4": (0.679, PaperMeanStd(2.46, 1.66), PaperMeanStd(0.17, 0.00), PaperMeanStd(99.0, 31.4)),
    "10": (0.500, PaperMeanStd(3.04, 2.18), PaperMeanStd(0.17, 0.01), PaperMeanStd(116.2, 71.3)),
    "all": (0.0, PaperMeanStd(None, None), PaperMeanStd(None, None), PaperMeanStd(None, None)),
}
DELAY_GROUPS = ("measured", "pi5")


@dataclass(frozen=True)
class Table4Settings:
    """What Table IV adds to its configuration (:func:`table4_config`): runs, dN, delay models, traces."""

    runs: int = 25
    """Runs per (method, delay model, dN)."""
    methods: tuple[str, ...] = METHODS
    """The controllers (:data:`rvhmpc.config.method.METHODS`), run on the same starts and seeds."""
    dNs: tuple[str, ...] = tuple(dN_label(d) for d in HORIZON_SETS)
    groups: tuple[str, ...] = DELAY_GROUPS
    """Delay models: "measured", "pi5" (module docstring) or "none"."""
    initial_tube_scale: float = 1.0
    """Diagnostic: the initial constraint uses this multiple of E (:func:`rotorpy_runs.initial_tube`)."""
    trace_dNs: tuple[str, ...] = ("0", "1")
    """dN values of the traced landings (first start, no delay, each method) in the report; () for none."""


@dataclass(frozen=True)
class Table4Row:
    """One row of Table IV (a delay model and a dN), ours beside the paper's; figures over the successful
    runs, fallback steps and tube exits over every run."""

    group: str
    dN: str
    delay_ms: float
    """The fixed delay (pi5), or the median measured solve time [ms]."""
    runs: int
    landed: int
    errors: int
    success_rate: float
    landing_time: MeanStd
    accuracy: MeanStd
    total_cost: MeanStd
    fallback_steps: MeanStd
    tube_exits: MeanStd
    paper_success_rate: float
    paper_landing_time: PaperMeanStd
    paper_accuracy: PaperMeanStd
    paper_total_cost: PaperMeanStd
    method: str = ""
    """The controller of the row ("paper" or "rvhmpc"; "" in results written before the methods)."""
    cost_per_step: MeanStd = field(default_factory=lambda: MeanStd(math.nan, math.nan, 0))
    """Total cost divided by the landing's steps, over the successful runs."""


@dataclass(frozen=True)
class Table4Result:
    """Table IV: the rows, every run, the outcomes counted, the traced landings, the set-up."""

    settings: Table4Settings
    seed: int
    rows: tuple[Table4Row, ...]
    runs: tuple[LandingRun, ...]
    outcomes: dict[str, int]
    wall_time_s: float
    versions: dict[str, str]
    traces: tuple[LandingTrace, ...]
    """Traced landings (``settings.trace_dNs``): the tube offset x - z0 step by step."""
    config: str
    """The base configuration of the runs (TOML; ``mpc.dN``, ``scenario.delay`` and the seed vary): the
    rvhmpc method's when it ran, else the first method's."""
    method_configs: dict[str, str] = field(default_factory=dict)
    """Each method's configuration (TOML)."""
    notes: tuple[str, ...] = ()
    """How the result was assembled, when not by one ``run_table4`` (:func:`merge_table4`)."""


def table4_config(cfg: Config) -> Config:
    """The Sec. V-C scenario on ``cfg`` (module docstring): RotorPy, Table III deck, EKF, foot contact."""
    R = dataclasses.replace
    return R(
        cfg,
        deck=R(cfg.deck, kind="table_iii", use_ekf=True),
        scenario=R(cfg.scenario, plant="rotorpy"),
        touchdown=R(cfg.touchdown, event="contact"),
    )


def table_iii_start(seed: int) -> tuple[float, float, float]:
    """A Table III start drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return float(rng.uniform(*TABLE_III_X)), float(rng.uniform(*TABLE_III_Y)), TABLE_III_Z


def delay_of(group: str, dN: str) -> str:
    """``scenario.delay`` of a delay model for ``dN``."""
    if group == "pi5":
        return f"{PAPER_TABLE2[dN][0].mean / 1e3:.5f}"
    if group in ("measured", "none"):
        return group
    raise ValueError(f"table4 groups: expected 'measured', 'pi5' or 'none', got {group!r}")


def _row(method: str, g: str, d: str, sel: list[LandingRun]) -> Table4Row:
    ok = [r for r in sel if r.success]
    paper = PAPER_TABLE4.get(d, (math.nan, *(PaperMeanStd(None, None),) * 3))
    delay = float(delay_of(g, d)) * 1e3 if g == "pi5" else mean_std([r.solve_ms_median for r in sel]).mean
    return Table4Row(
        group=g,
        dN=d,
        delay_ms=0.0 if g == "none" else delay,
        runs=len(sel),
        landed=len(ok),
        errors=sum(r.outcome == "error" for r in sel),
        success_rate=len(ok) / len(sel) if sel else math.nan,
        landing_time=mean_std([r.landing_time for r in ok]),
        accuracy=mean_std([r.position_error for r in ok]),
        total_cost=mean_std([r.total_cost for r in ok]),
        fallback_steps=mean_std([r.fallback_steps for r in sel]),
        tube_exits=mean_std([r.tube_exits for r in sel]),
        paper_success_rate=paper[0],
        paper_landing_time=paper[1],
        paper_accuracy=paper[2],
        paper_total_cost=paper[3],
        method=method,
        cost_per_step=mean_std([r.total_cost / r.steps for r in ok if r.steps]),
    )


def summarize(runs: tuple[LandingRun, ...], s: Table4Settings) -> tuple[Table4Row, ...]:
    """One row per (method, delay model, dN) of ``s``, in that order."""
    return tuple(
        _row(m, g, d, [r for r in runs if r.method == m and r.group == g and r.dN == d])
        for m in s.methods
        for g in s.groups
        for d in s.dNs
    )


def run_table4(req: ExperimentRequest, settings: Table4Settings | None = None) -> Table4Result:
    """Run the Table IV campaign (module docstring); ``req.runs`` overrides ``settings.runs`` and
    ``req.method`` (``--method``) runs that method alone."""
    s = settings or Table4Settings()
    s = dataclasses.replace(
        s, runs=req.n_runs(s.runs), methods=(req.method,) if req.method is not None else s.methods
    )
    for d in s.dNs:
        parse_dN(d)
    return merge_table4([_run_method(req, s, m) for m in s.methods])


def _run_method(req: ExperimentRequest, s: Table4Settings, method: str) -> Table4Result:
    """The campaign of one method: every (delay model, dN, start)."""
    t0 = time.perf_counter()
    seed = req.seed_or(DEFAULT_SEED)
    cfg = table4_config(with_method(req.cfg, method))
    tubes = cached_tubes(cfg)
    seeds = spawn_seeds(seed, s.runs)
    starts = [table_iii_start(sd) for sd in seeds]
    params = [LandingParams(g, d, delay_of(g, d), off) for g in s.groups for d in s.dNs for off in starts]
    tasks = make_tasks(params, seeds * (len(s.groups) * len(s.dNs)))
    recs = run_tasks(
        KERNEL,
        tasks,
        (cfg, tubes, s.initial_tube_scale),
        scheduler=req.scheduler,
        workers=req.workers,
        progress=req.progress,
        label=f"table4 ({method})",
    )
    runs = tuple(dataclasses.replace(r, method=method) for r in rows_of(tasks, recs))
    traces = tuple(
        dataclasses.replace(
            trace_landing(cfg, tubes, d, starts[0], seeds[0], initial_tube_scale=s.initial_tube_scale),
            method=method,
        )
        for d in s.trace_dNs
    )
    one = dataclasses.replace(s, methods=(method,))
    return Table4Result(
        settings=one,
        seed=seed,
        rows=summarize(runs, one),
        runs=runs,
        outcomes=_outcomes(runs),
        wall_time_s=time.perf_counter() - t0,
        versions=software_versions(),
        traces=traces,
        config=config_text(cfg),
        method_configs={method: config_text(cfg)},
    )


def _outcomes(runs: Sequence[LandingRun]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in runs:
        out[r.outcome] = out.get(r.outcome, 0) + 1
    return out


def merge_table4(parts: Sequence[Table4Result], notes: Sequence[str] = ()) -> Table4Result:
    """One Table IV of campaigns run separately, e.g. ``--method paper`` and ``--method rvhmpc`` with the
    same settings and seed: their runs side by side, the rows recomputed, wall times added; ``notes`` say
    how the parts were made (the report prints them).

    A part written before the methods (runs without a method) takes the method of its configuration.

    Raises
    ------
    ValueError
        No part, parts of different seeds or settings, or two parts of one method.
    """
    if not parts:
        raise ValueError("merge_table4: no result to merge")
    methods, runs, traces, configs = [], [], [], {}
    for p in parts:
        m = method_name(completed_config(p.config)[0])
        if m in methods:
            raise ValueError(f"merge_table4: two results of method {m!r}")
        if p.seed != parts[0].seed or dataclasses.replace(p.settings, methods=()) != dataclasses.replace(
            parts[0].settings, methods=()
        ):
            raise ValueError("merge_table4: the results differ in their seed or settings")
        methods.append(m)
        runs += [r if r.method else dataclasses.replace(r, method=m) for r in p.runs]
        traces += [t if t.method else dataclasses.replace(t, method=m) for t in p.traces]
        configs[m] = p.config
    s = dataclasses.replace(parts[0].settings, methods=tuple(methods))
    return Table4Result(
        settings=s,
        seed=parts[0].seed,
        rows=summarize(tuple(runs), s),
        runs=tuple(runs),
        outcomes=_outcomes(runs),
        wall_time_s=sum(p.wall_time_s for p in parts),
        versions=parts[0].versions,
        traces=tuple(traces),
        config=configs.get("rvhmpc", configs[methods[0]]),
        method_configs=configs,
        notes=tuple(notes),
    )


EXPERIMENT = Experiment(
    name="table4",
    summary="Table IV: dN vs success rate with computation delays, the paper's controller and ours "
    "(RotorPy, Table III deck, EKF)",
    result_type=Table4Result,
    run=run_table4,
)
