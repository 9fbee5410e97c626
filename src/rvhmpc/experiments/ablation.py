"""The ablation (issue 17, ``rvhmpc experiment ablation``): envelope scenarios with each departure from the
paper's problem switched off in turn.

A variant is a set of departures (:data:`rvhmpc.config.method.DEPARTURES`) switched off on the rvhmpc
method: "rvhmpc" (none off: the packaged default), "no NAME" (the departure NAME off, every other on) and
"paper" (all off: ``--method paper``). :func:`variant_config` sets the fields. Every variant runs every
scenario of :mod:`rvhmpc.experiments.envelope` it is given on the same seeds: run i of every (variant,
scenario) has the seed ``SeedSequence(seed).spawn(runs)[i]`` (common random numbers, as in the envelope:
a variant's run i has the same deck phase, start and wind as every other variant's), so the variants are
compared on paired runs. With the envelope's seed (:data:`~rvhmpc.experiments.paper.envelope.ENVELOPE_SEED`)
the "rvhmpc" variant's runs are the first runs of the committed envelope campaign.

The result has one row per (variant, scenario): the success count, the median and largest touchdown
figures, the mean landing time, the failure causes counted; every run is a row of runs.csv.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config, TouchdownConfig
from rvhmpc.config.method import DEPARTURES, departures
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.envelope import SCENARIOS, EnvelopeRun, scenario_config
from rvhmpc.experiments.paper import Experiment, ExperimentRequest
from rvhmpc.experiments.paper.common import (
    MeanStd,
    Spread,
    config_text,
    mean_std,
    software_versions,
    spread,
    with_method,
)
from rvhmpc.experiments.paper.envelope import ENVELOPE_SEED
from rvhmpc.experiments.paper.pilots import PilotPool
from rvhmpc.experiments.runner import Kernel, Task, make_tasks, run_tasks, spawn_seeds
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube

__all__ = [
    "EXPERIMENT",
    "AblationResult",
    "AblationRow",
    "AblationRun",
    "AblationSettings",
    "run_ablation",
    "variant_config",
    "variant_names",
]


def variant_names() -> tuple[str, ...]:
    """ "rvhmpc", "no NAME" for each departure, "paper", in the order of the report."""
    return ("rvhmpc", *(f"no {d.name}" for d in DEPARTURES), "paper")


def variant_config(base: Config, variant: str) -> Config:
    """``base`` at the rvhmpc method with the departures of ``variant`` off (module docstring).

    Raises
    ------
    ConfigError
        An unknown variant, naming the known ones.
    """
    if variant == "paper":
        return with_method(base, "paper")
    cfg = with_method(base, "rvhmpc")
    if variant == "rvhmpc":
        return cfg
    by_name = {f"no {d.name}": d for d in DEPARTURES}
    if variant not in by_name:
        raise ConfigError(f"ablation variant: unknown {variant!r}; choose among {', '.join(variant_names())}")
    for section, table in by_name[variant].paper.items():
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **table)})
    return cfg


@dataclass(frozen=True)
class AblationSettings:
    """The ablation's own settings."""

    runs: int = 10
    """Runs per (variant, scenario)."""
    scenarios: tuple[str, ...] = ("table3", "gust", "wind", "stewart")
    """Envelope scenarios (:data:`~rvhmpc.experiments.envelope.SCENARIOS`)."""
    variants: tuple[str, ...] = variant_names()


@dataclass(frozen=True)
class AblationRun:
    """One run of a variant in a scenario (a row of runs.csv); figures as :class:`EnvelopeRun`'s."""

    variant: str
    scenario: str
    seed: int
    outcome: str
    success: bool
    cause: str
    """The outcome and the failed ``[touchdown]`` criteria ("" for a success)."""
    position_error: float
    normal_speed: float
    tangential_speed: float
    attitude_error_deg: float
    landing_time: float
    fallback_steps: int
    error: str = ""

    @classmethod
    def of(cls, variant: str, run: EnvelopeRun) -> AblationRun:
        return cls(
            variant,
            run.scenario,
            run.seed,
            run.outcome,
            run.success,
            run.cause,
            run.position_error,
            run.normal_speed,
            run.tangential_speed,
            run.attitude_error_deg,
            run.landing_time,
            run.fallback_steps,
            run.error,
        )


@dataclass(frozen=True)
class AblationRow:
    """One (variant, scenario): success count, touchdown figures (median / max over the touchdowns),
    the mean landing time, the failure causes ("cause: count; ...", most frequent first)."""

    variant: str
    scenario: str
    departures_off: tuple[str, ...]
    runs: int
    landed: int
    position_error: Spread
    attitude_error_deg: Spread
    normal_speed: Spread
    landing_time: MeanStd
    causes: str


@dataclass(frozen=True)
class AblationResult:
    """The ablation: the rows, every run, the variants' configurations, the set-up."""

    settings: AblationSettings
    seed: int
    rows: tuple[AblationRow, ...]
    runs: tuple[AblationRun, ...]
    touchdown: TouchdownConfig
    wall_time_s: float
    versions: dict[str, str]
    config: str
    """The base configuration (TOML): the "rvhmpc" variant; each other variant switches off its row's
    departures."""


@dataclass(frozen=True)
class _Params:
    variant: str
    scenario: str


@dataclass
class _Context:
    configs: Mapping[str, Config]
    pilots: PilotPool


def _setup(shared: tuple[Mapping[str, Config], Mapping[str, AxisTube]]) -> _Context:
    configs, tubes = shared
    return _Context(configs, PilotPool(tubes))


def _run(ctx: _Context, task: Task) -> AblationRun:
    p: _Params = task.params
    cfg, start = scenario_config(ctx.configs[p.variant], SCENARIOS[p.scenario], task.seed)
    res = ctx.pilots.land(cfg, start)
    return AblationRun.of(p.variant, EnvelopeRun.from_result(p.scenario, task.seed, start, res))


KERNEL = Kernel(setup=_setup, run=_run)


def summarize(runs: tuple[AblationRun, ...], s: AblationSettings, base: Config) -> tuple[AblationRow, ...]:
    """One row per (variant, scenario) of ``s``."""
    rows = []
    for v in s.variants:
        off = tuple(d.name for d in DEPARTURES if d not in departures(variant_config(base, v)))
        for name in s.scenarios:
            sel = [r for r in runs if r.variant == v and r.scenario == name]
            causes = Counter(r.cause for r in sel if not r.success)
            rows.append(
                AblationRow(
                    variant=v,
                    scenario=name,
                    departures_off=off,
                    runs=len(sel),
                    landed=sum(r.success for r in sel),
                    position_error=spread([r.position_error for r in sel]),
                    attitude_error_deg=spread([r.attitude_error_deg for r in sel]),
                    normal_speed=spread([r.normal_speed for r in sel]),
                    landing_time=mean_std([r.landing_time for r in sel]),
                    causes="; ".join(f"{c}: {n}" for c, n in sorted(causes.items(), key=lambda kv: -kv[1])),
                )
            )
    return tuple(rows)


def _settings(req: ExperimentRequest, s: AblationSettings) -> AblationSettings:
    if req.method is not None:
        raise ConfigError(
            "--method: the ablation runs every variant from rvhmpc to paper (its `variants`); drop --method"
        )
    names = tuple(dict.fromkeys(req.scenarios)) if req.scenarios else s.scenarios
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown or not names:
        raise ConfigError(
            f"--scenarios: unknown scenario(s) {unknown or names}; choose among {', '.join(SCENARIOS)}"
        )
    for v in s.variants:
        variant_config(req.cfg, v)  # an unknown variant fails before any run
    return dataclasses.replace(s, runs=req.n_runs(s.runs), scenarios=names)


def run_ablation(req: ExperimentRequest, settings: AblationSettings | None = None) -> AblationResult:
    """Run the ablation (module docstring); ``req.runs`` and ``req.scenarios`` override ``settings``.

    Raises
    ------
    ConfigError
        ``--method`` given (the variants are the methods), an unknown scenario or variant, a bad run count
        or seed.
    """
    t0 = time.perf_counter()
    s = _settings(req, settings or AblationSettings())
    seed = req.seed_or(ENVELOPE_SEED)
    configs = {v: variant_config(req.cfg, v) for v in s.variants}
    tubes = cached_tubes(configs[s.variants[0]])
    for v, c in configs.items():  # the departures change the cost and the reference, never the tubes
        if not all(np.array_equal(t.E.b, u.E.b) for t, u in zip(tubes.values(), cached_tubes(c).values())):
            raise ConfigError(f"ablation variant {v!r}: its tubes differ from {s.variants[0]!r}'s")
        for name in s.scenarios:
            scenario_config(c, SCENARIOS[name], 0)
    seeds = spawn_seeds(seed, s.runs)
    params = [_Params(v, name) for v in s.variants for name in s.scenarios for _ in seeds]
    tasks = make_tasks(params, seeds * (len(s.variants) * len(s.scenarios)))
    recs = run_tasks(
        KERNEL,
        tasks,
        (configs, tubes),
        scheduler=req.scheduler,
        workers=req.workers,
        progress=req.progress,
        label="ablation",
    )
    nan = math.nan
    runs = tuple(
        r.row
        if r.ok
        else AblationRun(
            t.params.variant,
            t.params.scenario,
            t.seed,
            "error",
            False,
            "error",
            nan,
            nan,
            nan,
            nan,
            nan,
            0,
            r.error,
        )
        for t, r in zip(tasks, recs)
    )
    base = configs["rvhmpc"] if "rvhmpc" in configs else with_method(req.cfg, "rvhmpc")
    return AblationResult(
        settings=s,
        seed=seed,
        rows=summarize(runs, s, req.cfg),
        runs=runs,
        touchdown=req.cfg.touchdown,
        wall_time_s=time.perf_counter() - t0,
        versions=software_versions(),
        config=config_text(base),
    )


EXPERIMENT = Experiment(
    name="ablation",
    summary="Ablation: envelope scenarios with each departure from the paper's problem switched off in turn "
    "(RotorPy landings)",
    result_type=AblationResult,
    run=run_ablation,
)
