"""W from logged runs (``rvhmpc tube --w-from RUNS.json``): residual logs and the per-axis proposal.

A *step log* holds, for each run, the control steps' times, axis states (as the controller used them)
and axis inputs: :func:`step_log` makes one from landing results (e.g. an envelope campaign with
``--steps FILE``), :func:`load_step_log` reads it back. :func:`propose_w` turns it into a proposed
``axes.*.w_max`` per axis holding the stated share of the residual *vectors*
(:func:`rvhmpc.tube.identify.propose_w_vectors`), and the fraction of each scenario's residuals inside
the W in use. :func:`design_from_data` designs and certifies the tubes of that W (``rvhmpc tube --w-from
STEPS --design``); the tube file carries the W, so ``rvhmpc land --tube FILE`` flies it.
Only steps flown by the robust VH-MPC (phase "landing") enter:
W bounds what the tube must absorb, and the hold before the landing pins the simulated vehicle (its
residuals are exactly 0 and would inflate the coverage). Runs whose commands take effect late (a
computation delay) do not hold u_k over [t_k, t_k+1] and are left out.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError, RvhmpcError
from rvhmpc.mission import LandingResult, Phase
from rvhmpc.mission.guarantee import step_rates
from rvhmpc.models import axis_model, disturbance_map
from rvhmpc.tube.identify import (
    WProposal,
    box_coverage,
    component_coverage,
    propose_w_max,
    propose_w_vectors,
)

__all__ = [
    "STEP_LOG_FORMAT",
    "StepLogError",
    "design_from_data",
    "hover_feasible_region",
    "load_step_log",
    "log_rates",
    "propose_w",
    "step_log",
]

STEP_LOG_FORMAT = "rvhmpc-steps/1"
AXES = ("x", "y", "z")
INPUT_INDEX = {"x": 0, "y": 1, "z": 2}
#: The phase whose steps the residuals come from (:class:`rvhmpc.mission.Phase`).
LANDING_PHASE = Phase.LANDING.value


class StepLogError(RvhmpcError):
    """A step log is missing, unreadable or malformed (the message names the file and the field)."""


def step_log(runs: Iterable[tuple[str, int, LandingResult]]) -> dict[str, Any]:
    """A JSON-ready step log of (scenario, seed, result) triples."""
    out = []
    dt = None
    for scenario, seed, res in runs:
        cfg = res.config
        dt = cfg.mpc.dt
        recs = res.records
        out.append(
            {
                "scenario": scenario,
                "seed": int(seed),
                "delayed": cfg.scenario.delay != "none" or cfg.control.delay_compensation > 0,
                "t": [r.t for r in recs],
                "phase": [r.phase for r in recs],
                "x": {a: [np.asarray(r.x[a]).tolist() for r in recs] for a in AXES},
                "u": [np.asarray(r.u).tolist() for r in recs],
            }
        )
    return {"format": STEP_LOG_FORMAT, "dt": dt, "runs": out}


def load_step_log(path: str | Path) -> dict[str, Any]:
    """Read a step log, checking its structure.

    Raises
    ------
    StepLogError
        Naming the file and what is wrong.
    """
    p = Path(path)
    if not p.is_file():
        raise StepLogError(
            f"--w-from: {str(p)!r} is not a file; give a step log written by `rvhmpc experiment "
            "envelope --steps FILE`"
        )
    try:
        data = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StepLogError(f"{p}: not a readable JSON step log ({exc})") from None
    if not isinstance(data, Mapping) or data.get("format") != STEP_LOG_FORMAT:
        raise StepLogError(f"{p}: not a step log (expected format {STEP_LOG_FORMAT!r})")
    if not isinstance(data.get("runs"), list) or not isinstance(data.get("dt"), (int, float)):
        raise StepLogError(f"{p}: the fields 'runs' (a list) and 'dt' (seconds) are required")
    for i, run in enumerate(data["runs"]):
        for key in ("scenario", "t", "x", "u"):
            if key not in run:
                raise StepLogError(f"{p}: runs[{i}].{key} is missing")
    return data


def log_rates(
    cfg: Config, log: Mapping[str, Any]
) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
    """The residual disturbance rates of a step log: pooled per axis, and per scenario and axis.

    Returns
    -------
    pooled : dict
        axis -> (K, n) ndarray of rates (ZOH model) of every undelayed run's landing steps.
    per_scenario : dict
        scenario -> axis -> (K_s, n) ndarray.

    Raises
    ------
    StepLogError
        When the log's period differs from ``cfg.mpc.dt``.
    """
    dt = float(log["dt"])
    if not math.isclose(dt, cfg.mpc.dt):
        raise StepLogError(f"the step log has dt = {dt} s but mpc.dt = {cfg.mpc.dt} s; use the same period")
    models = {}
    for a in AXES:
        m = axis_model(a)
        d = m.discretize(dt)
        models[a] = (d.A, d.B, disturbance_map(m.A, dt, "zoh"))
    pooled: dict[str, list[np.ndarray]] = defaultdict(list)
    per_scen: dict[str, dict[str, list[np.ndarray]]] = defaultdict(lambda: defaultdict(list))
    for run in log["runs"]:
        if run.get("delayed"):
            continue
        # logs without phases (older files): every step
        rates = step_rates(run["t"], run.get("phase"), run["x"], np.asarray(run["u"], float), models, dt)
        for a in AXES:
            pooled[a].append(rates[a])
            per_scen[run["scenario"]][a].append(rates[a])
    out = {a: np.vstack(pooled[a]) if pooled[a] else np.zeros((0, len(models[a][0]))) for a in AXES}
    scen = {s: {a: np.vstack(v[a]) for a in AXES} for s, v in per_scen.items()}
    return out, scen


def propose_w(
    cfg: Config,
    log: Mapping[str, Any],
    coverage: float,
    in_use: Mapping[str, np.ndarray] | None = None,
) -> tuple[dict[str, WProposal], dict[str, dict[str, float]], dict[str, dict[str, np.ndarray]]]:
    """Proposed W per axis (all undelayed runs pooled) holding ``coverage`` of the residual vectors
    (:func:`rvhmpc.tube.identify.propose_w_vectors`) and, per scenario and axis, the fraction of its
    residual vectors inside the W in use (``cfg.axes.*.w_max`` and ``tube.disturbance_scale``) and the
    same per component (:func:`rvhmpc.tube.identify.component_coverage`: a W with a zero component holds
    no residual vector of a real plant, so the per-component figures say which part it misses).
    ``in_use`` (per axis, w_max in ZOH rates) replaces the config's W in use, e.g. a tube file's W
    measured on held-out runs (``rvhmpc tube --w-from STEPS --w-in TUBE.json``).

    Raises
    ------
    StepLogError
        When the log's period differs from ``cfg.mpc.dt``.
    """
    pooled, per_scen = log_rates(cfg, log)
    if in_use is None:
        in_use = {a: cfg.tube.disturbance_scale * np.asarray(cfg.axes[a].w_max, float) for a in AXES}
    in_use = {a: np.asarray(in_use[a], float) for a in AXES}
    proposals = {}
    for a in AXES:
        rates = pooled[a]
        w = propose_w_vectors(rates, coverage)
        w_each = propose_w_max(rates, coverage)
        current = in_use[a]
        proposals[a] = WProposal(
            a,
            len(rates),
            coverage,
            w,
            box_coverage(rates, w),
            box_coverage(rates, current),
            component_coverage(rates, current),
            w_each,
            box_coverage(rates, w_each),
            current,
        )
    inside: dict[str, dict[str, float]] = {}
    inside_each: dict[str, dict[str, np.ndarray]] = {}
    for scen, axes in per_scen.items():
        inside[scen] = {a: box_coverage(axes[a], in_use[a]) for a in AXES}
        inside_each[scen] = {a: component_coverage(axes[a], in_use[a]) for a in AXES}
    return proposals, inside, inside_each


def design_from_data(cfg: Config, proposals: Mapping[str, WProposal]) -> dict[str, Any]:
    """Certified tubes (``cfg.tube.gain``) for the W of ``proposals``: ``design_tubes`` with their w_max.

    The residual rates are those of the ZOH disturbance model, so ``tube.disturbance_model`` must be
    "zoh"; ``tube.disturbance_scale`` is not applied (the W is the data's).

    Raises
    ------
    ConfigError
        When ``tube.disturbance_model`` is not "zoh".
    InfeasibleSetError
        When X - E or U - K E is empty for that W (the data need a W the bounds cannot carry).
    """
    from rvhmpc.tube import design_tubes

    if cfg.tube.disturbance_model != "zoh":
        raise ConfigError(
            f"tube.disturbance_model: a W from data is in the rates of the ZOH model; set it to 'zoh' "
            f"(got {cfg.tube.disturbance_model!r})"
        )
    return dict(design_tubes(cfg, w_max={a: proposals[a].w_max for a in AXES}))


def hover_feasible_region(cfg: Config, tubes: Mapping[str, Any]) -> list[tuple[float, float]]:
    """The Sec. V-B measure for ``tubes``: per axis x, y, z, the interval of start offsets from the
    target, at hover over a flat deck, from which the first problem is feasible [m]
    (:mod:`rvhmpc.experiments.paper.feasibility`, the case "hover, flat deck", our bounds)."""
    import logging

    from rvhmpc.experiments.paper.feasibility import CASES, _Problem, case_ranges

    quiet = logging.getLogger("rvhmpc.mpc.vhmpc")
    level, quiet.level = quiet.level, logging.ERROR  # infeasible probes are the point, not warnings
    try:
        base, intervals = case_ranges(_Problem(cfg, tubes, CASES[0], cfg.vehicle.gear_height))
    finally:
        quiet.setLevel(level)
    return [(float(b + lo), float(b + hi)) for b, (lo, hi, _, _) in zip(base, intervals)]
