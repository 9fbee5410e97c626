"""Issue 9's envelope campaign (``rvhmpc experiment envelope``): every scenario of
:mod:`rvhmpc.experiments.envelope`, seeded RotorPy landings each, on the shared runner.

One task per (scenario, run): :func:`~rvhmpc.experiments.envelope.scenario_config` turns the base
configuration and the run's seed into the run's configuration (the scenario's overrides, a random deck
phase, the wind direction) and start; :func:`~rvhmpc.experiments.landing.run_landing` lands it with the
worker's pilot for that scenario (a :class:`~rvhmpc.experiments.paper.pilots.PilotPool`: one controller
per distinct set of controller settings, reset between runs); the row is
:class:`~rvhmpc.experiments.envelope.EnvelopeRun`. Run i of every scenario has the seed
``SeedSequence(seed).spawn(runs)[i]`` (common random numbers: the scenarios are compared on paired runs,
and a run does not depend on which scenarios are selected). The campaign's default seed,
:data:`ENVELOPE_SEED`, is not one the tests use, so the published table is not the one the tests tuned.

Per scenario the result has the success count (against issue 9's target), the touchdown figures
(median and maximum), the landing time, the time to commit, the fallback steps, the go-arounds and the
failure causes counted (the outcome and its failed criteria). With ``steps_path`` the step log of every
run (:func:`rvhmpc.experiments.wdata.step_log`) is written for ``rvhmpc tube --w-from``.

:func:`install_envelope` replaces the campaign by another one (a registered experiment of the same name).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rvhmpc.config import Config, TouchdownConfig
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.envelope import SCENARIOS, EnvelopeRun, Scenario, scenario_config
from rvhmpc.experiments.paper import Experiment, ExperimentRequest, register_experiment
from rvhmpc.experiments.paper.common import MeanStd, Spread, config_text, mean_std, software_versions, spread
from rvhmpc.experiments.paper.pilots import PilotPool
from rvhmpc.experiments.runner import Kernel, RunRecord, Task, make_tasks, run_tasks, spawn_seeds
from rvhmpc.experiments.wdata import STEP_LOG_FORMAT, step_log
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube

__all__ = [
    "ENVELOPE_SEED",
    "EXPERIMENT",
    "CauseCount",
    "EnvelopeResult",
    "EnvelopeRow",
    "EnvelopeSettings",
    "install_envelope",
    "run_envelope",
]

#: Default campaign seed (the tests use other seeds).
ENVELOPE_SEED = 1009


@dataclass(frozen=True)
class EnvelopeSettings:
    """The campaign's own settings."""

    runs: int = 40
    """Runs per scenario."""
    scenarios: tuple[str, ...] = tuple(SCENARIOS)
    """Names in :data:`~rvhmpc.experiments.envelope.SCENARIOS`, in the order of the report."""


@dataclass(frozen=True)
class CauseCount:
    """A failure cause (:attr:`EnvelopeRun.cause`) and how many runs of a scenario it ended."""

    cause: str
    count: int


@dataclass(frozen=True)
class RowGuarantee:
    """A scenario's guarantee, its runs' landing steps pooled (:mod:`rvhmpc.mission.guarantee`).

    Attributes
    ----------
    w_steps : int
        Landing steps with a residual (runs with delayed commands have none).
    in_w : (4,) tuple of float
        Share of them whose residual vector lies in W on x, y, z and on all axes at once (nan: none).
    e_steps : int
        Landing steps with a nominal plan.
    in_e : float
        Share of them with x - z_0 in E (nan: none).
    bound : tuple of float
        The largest certified touchdown bound over the runs (position [m], tangential speed [m/s], normal
        speed [m/s], attitude [deg]); empty without runs.
    prediction_measured : bool
        Every run's bound has the deck prediction error in it.
    delayed : bool
        Some run's commands took effect late.
    """

    w_steps: int = 0
    in_w: tuple[float, ...] = (math.nan,) * 4
    e_steps: int = 0
    in_e: float = math.nan
    bound: tuple[float, ...] = ()
    prediction_measured: bool = False
    delayed: bool = False


def row_guarantee(sel: list[EnvelopeRun]) -> RowGuarantee:
    """The pooled guarantee of a scenario's runs ``sel``."""
    w = sum(r.w_steps for r in sel)
    e = sum(r.e_steps for r in sel)
    bounds = [r.bound for r in sel if r.bound]
    return RowGuarantee(
        w_steps=w,
        in_w=tuple(sum(r.w_in[i] for r in sel) / w if w else math.nan for i in range(4)),
        e_steps=e,
        in_e=sum(r.e_in for r in sel) / e if e else math.nan,
        bound=tuple(float(max(b[i] for b in bounds)) for i in range(4)) if bounds else (),
        prediction_measured=bool(bounds) and all(r.prediction_measured for r in sel if r.bound),
        delayed=any(r.delayed for r in sel),
    )


@dataclass(frozen=True)
class EnvelopeRow:
    """One scenario of the envelope table.

    Attributes
    ----------
    scenario, description : str
    overrides : str
        The scenario's changes to the base configuration ("section.field = value; ...").
    runs, landed, errors : int
        Runs, successful landings, runs that raised.
    target : float
        Issue 9's required success fraction (nan: none).
    position_error, normal_speed, tangential_speed : Spread  [m], [m/s], [m/s]
        Median and maximum over the runs with a touchdown.
    attitude_error_deg : Spread  [deg]
    landing_time, time_to_commit : MeanStd  [s]
        From the commit to the touchdown; from enabling the landing to the commit.
    fallback_steps : MeanStd
        Per run.
    go_arounds : int
        Over all runs.
    causes : tuple of CauseCount
        Most frequent first.
    guarantee : RowGuarantee
        The runs' guarantee pooled (:mod:`rvhmpc.mission.guarantee`).
    """

    scenario: str
    description: str
    overrides: str
    runs: int
    landed: int
    errors: int
    target: float
    position_error: Spread
    normal_speed: Spread
    tangential_speed: Spread
    attitude_error_deg: Spread
    landing_time: MeanStd
    time_to_commit: MeanStd
    fallback_steps: MeanStd
    go_arounds: int
    causes: tuple[CauseCount, ...]
    guarantee: RowGuarantee = RowGuarantee()

    @property
    def meets_target(self) -> bool | None:
        """The success count reaches the target (None: no target)."""
        if not math.isfinite(self.target):
            return None
        return self.landed >= math.ceil(self.target * self.runs - 1e-9)


@dataclass(frozen=True)
class EnvelopeResult:
    """The envelope campaign: the table, every run, the tolerances and the set-up."""

    settings: EnvelopeSettings
    seed: int
    rows: tuple[EnvelopeRow, ...]
    runs: tuple[EnvelopeRun, ...]
    touchdown: TouchdownConfig
    """The success criteria (the base configuration's)."""
    wall_time_s: float
    versions: dict[str, str]
    config: str
    """The base configuration (TOML); each scenario changes it as its row says."""


@dataclass(frozen=True)
class _Params:
    scenario: str


@dataclass
class _Context:
    base: Config
    pilots: PilotPool
    keep_steps: bool


def _setup(shared: tuple[Config, Mapping[str, AxisTube], bool]) -> _Context:
    base, tubes, keep_steps = shared
    return _Context(base, PilotPool(tubes), keep_steps)


def _run(ctx: _Context, task: Task) -> tuple[EnvelopeRun, dict[str, Any] | None]:
    name = task.params.scenario
    cfg, start = scenario_config(ctx.base, SCENARIOS[name], task.seed)
    res = ctx.pilots.land(cfg, start)
    steps = step_log([(name, task.seed, res)])["runs"][0] if ctx.keep_steps else None
    return EnvelopeRun.from_result(name, task.seed, start, res), steps


KERNEL = Kernel(setup=_setup, run=_run)


def _overrides_text(sc: Scenario) -> str:
    parts = [f"{sec}.{k} = {v!r}" for sec, fields in sc.overrides.items() for k, v in fields.items()]
    mean, amp, gust = sc.wind_speed
    if mean or amp or gust:
        parts.append(
            f"horizontal wind {mean:g} m/s mean, {amp:g} m/s sinusoid, {gust:g} m/s gust (random direction)"
        )
    parts.append(f"start in {list(sc.start_low)} .. {list(sc.start_high)} m")
    return "; ".join(parts)


def summarize(runs: tuple[EnvelopeRun, ...], names: tuple[str, ...]) -> tuple[EnvelopeRow, ...]:
    """The envelope table of ``runs``, one row per scenario of ``names``."""
    rows = []
    for name in names:
        sc = SCENARIOS[name]
        sel = [r for r in runs if r.scenario == name]
        causes = Counter(r.cause for r in sel if not r.success)
        rows.append(
            EnvelopeRow(
                scenario=name,
                description=sc.description,
                overrides=_overrides_text(sc),
                runs=len(sel),
                landed=sum(r.success for r in sel),
                errors=sum(r.outcome == "error" for r in sel),
                target=math.nan if sc.target is None else float(sc.target),
                position_error=spread([r.position_error for r in sel]),
                normal_speed=spread([r.normal_speed for r in sel]),
                tangential_speed=spread([r.tangential_speed for r in sel]),
                attitude_error_deg=spread([r.attitude_error_deg for r in sel]),
                landing_time=mean_std([r.landing_time for r in sel]),
                time_to_commit=mean_std([r.time_to_commit for r in sel]),
                fallback_steps=mean_std([float(r.fallback_steps) for r in sel]),
                go_arounds=sum(r.go_arounds for r in sel),
                causes=tuple(
                    CauseCount(c, n) for c, n in sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))
                ),
                guarantee=row_guarantee(sel),
            )
        )
    return tuple(rows)


def _scenarios(req: ExperimentRequest, settings: EnvelopeSettings) -> tuple[str, ...]:
    names = tuple(req.scenarios) if req.scenarios else settings.scenarios
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown or not names:
        raise ConfigError(
            f"--scenarios: unknown scenario(s) {unknown or names}; choose among {', '.join(SCENARIOS)}"
        )
    return tuple(dict.fromkeys(names))


def _write_steps(path: str, cfg: Config, records: tuple[RunRecord, ...]) -> None:
    entries = [r.row[1] for r in records if r.ok and r.row[1] is not None]
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"format": STEP_LOG_FORMAT, "dt": cfg.mpc.dt, "runs": entries}))


def run_envelope(req: ExperimentRequest, settings: EnvelopeSettings | None = None) -> EnvelopeResult:
    """Run the envelope campaign (module docstring); ``req.runs`` and ``req.scenarios`` override ``settings``.

    Raises
    ------
    ConfigError
        An unknown scenario name (naming ``--scenarios`` and the known ones), a bad run count or seed.
    """
    t0 = time.perf_counter()
    s = settings or EnvelopeSettings()
    s = dataclasses.replace(s, runs=req.n_runs(s.runs), scenarios=_scenarios(req, s))
    seed = req.seed_or(ENVELOPE_SEED)
    base = req.cfg
    for name in s.scenarios:  # a bad override fails here, naming its field, before any run
        scenario_config(base, SCENARIOS[name], 0)
    tubes = cached_tubes(base)
    seeds = spawn_seeds(seed, s.runs)
    params = [_Params(name) for name in s.scenarios for _ in seeds]
    tasks = make_tasks(params, seeds * len(s.scenarios))
    recs = run_tasks(
        KERNEL,
        tasks,
        (base, tubes, req.steps_path is not None),
        scheduler=req.scheduler,
        workers=req.workers,
        progress=req.progress,
        label="envelope",
    )
    runs = tuple(
        r.row[0]
        if r.ok
        else EnvelopeRun.failed(
            t.params.scenario, t.seed, scenario_config(base, SCENARIOS[t.params.scenario], t.seed)[1], r.error
        )
        for t, r in zip(tasks, recs)
    )
    if req.steps_path is not None:
        _write_steps(req.steps_path, base, recs)
    return EnvelopeResult(
        settings=s,
        seed=seed,
        rows=summarize(runs, s.scenarios),
        runs=runs,
        touchdown=base.touchdown,
        wall_time_s=time.perf_counter() - t0,
        versions=software_versions(),
        config=config_text(base),
    )


EXPERIMENT = Experiment(
    name="envelope",
    summary="Issue 9's envelope: deck phase, Stewart deck, wind, gust, deck noise, delay (RotorPy landings)",
    result_type=EnvelopeResult,
    run=run_envelope,
)


def install_envelope(
    run: Callable[[ExperimentRequest], Any], result_type: type, summary: str | None = None
) -> None:
    """Replace the envelope campaign by ``run(request) -> result`` (a frozen dataclass ``result_type``)."""
    register_experiment(Experiment("envelope", summary or EXPERIMENT.summary, result_type, run), replace=True)
