"""RotorPy landing campaigns (Table IV, the hardware case): one :func:`run_landing` per task, one row each.

The experiment's configuration (deck, plant, EKF, touchdown event) is the campaign's base; a task holds
what varies between its runs (dN, the delay model, the start), and its configuration is the base with
``mpc.dN``, ``scenario.delay`` and ``scenario.seed`` set (:func:`run_config`). The worker context is the
base, the tubes (designed once in the driver, shipped once per worker), an optional diagnostic scaling of
the initial-constraint set (:func:`initial_tube`) and a :class:`~rvhmpc.experiments.paper.pilots.PilotPool`:
one pilot per (dN, controller settings), reset between runs, so a worker builds each controller once.
Besides the touchdown figures a row carries diagnostics of where an error comes from (:func:`tube_exits`,
the plan's arrival time).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.landing import run_landing
from rvhmpc.experiments.paper.common import parse_dN
from rvhmpc.experiments.paper.pilots import PilotPool
from rvhmpc.experiments.runner import Kernel, RunRecord, Task
from rvhmpc.mission import LandingResult
from rvhmpc.sets import Polytope
from rvhmpc.tube.design import AxisTube

__all__ = [
    "KERNEL",
    "LandingParams",
    "LandingRun",
    "LandingTrace",
    "error_run",
    "initial_tube",
    "landing_row",
    "rows_of",
    "run_config",
    "trace_landing",
    "tube_exits",
]


@dataclass(frozen=True)
class LandingParams:
    """The scenario of one RotorPy run.

    Attributes
    ----------
    group : str
        Label of the configuration the run belongs to (e.g. "measured" / "pi5" delays).
    dN : str
        Horizon search width ("all" = every horizon).
    delay : str
        ``scenario.delay``: "none", "measured" or seconds.
    offset : (3,) tuple  [m]
        Start (hover) relative to the deck centre.
    """

    group: str
    dN: str
    delay: str
    offset: tuple[float, float, float]


def run_config(base: Config, p: LandingParams, seed: int) -> Config:
    """The configuration of one run: ``base`` with the run's ``mpc.dN``, ``scenario.delay`` and seed."""
    return dataclasses.replace(
        base,
        mpc=dataclasses.replace(base.mpc, dN=parse_dN(p.dN)),
        scenario=dataclasses.replace(base.scenario, delay=p.delay, seed=int(seed)),
    )


@dataclass(frozen=True)
class LandingRun:
    """One RotorPy run (a row of runs.csv)."""

    index: int
    seed: int
    group: str
    dN: str
    delay: str
    start_x: float
    start_y: float
    start_z: float
    outcome: str
    success: bool
    landing_time: float
    position_error: float
    normal_speed: float
    tangential_speed: float
    attitude_error_deg: float
    total_cost: float
    steps: int
    fallback_steps: int
    safe_input_steps: int
    tube_exits: int
    """Steps after which the state left the predicted tube z_k(1) + E on some axis (w outside W)."""
    arrival_time: float
    """Time of the first step executed with N* = 1 (the plan's arrival) [s]; nan if never."""
    first_horizon: int
    solve_ms_median: float
    solve_ms_max: float
    reasons: str
    error: str = ""
    method: str = ""
    """The controller (:func:`rvhmpc.config.method.method_name`) where a campaign compares methods."""


def tube_exits(result: LandingResult, tubes: Mapping[str, AxisTube], tol: float = 1e-9) -> int:
    """Steps k whose next axis state x(k+1) lies outside z_k(1) + E on some axis (Prop. 1's premise)."""
    return sum(_exits(result, tubes, tol))


def initial_tube(tubes: Mapping[str, AxisTube], scale: float) -> dict[str, AxisTube]:
    """The tubes with the set of the initial constraint x(k) in z_k(0) + E (eq. 7b) scaled to ``scale`` E.

    The tightened sets X - E and U - K E are kept. A diagnostic: ``scale < 1`` limits how far the
    optimiser may place the nominal state from the measured one (see the Table IV report), at the price of
    Proposition 1 (the shifted plan then meets only x in z + E).
    """
    if scale == 1.0:
        return dict(tubes)
    if not 0.0 < scale <= 1.0:
        raise ValueError(f"initial_tube_scale: must be in (0, 1], got {scale}")
    return {a: dataclasses.replace(t, E=Polytope(t.E.A, scale * np.asarray(t.E.b))) for a, t in tubes.items()}


@dataclass(frozen=True)
class LandingTrace:
    """Where a landing's touchdown error comes from: the tube offset x(k) - z_k(0) step by step.

    Attributes
    ----------
    dN : str
    seed : int
    outcome : str
    position_error : float  [m]
        At touchdown (nan without one).
    t : tuple of float  [s]
    N : tuple of int
        Chosen horizon per step (0: no feasible horizon).
    offset_x, offset_y : tuple of float  [m]
        Position component of x(k) - z_k(0) on the x and y axes (nan when no plan); the initial
        constraint x(k) in z_k(0) + E (eq. 7b) bounds it by E's half-width.
    tube_halfwidth_x, tube_halfwidth_y : float  [m]
        E's position half-widths.
    exits : tuple of bool
        The next state left the predicted tube z_k(1) + E (a disturbance outside W).
    """

    dN: str
    seed: int
    outcome: str
    position_error: float
    t: tuple[float, ...]
    N: tuple[int, ...]
    offset_x: tuple[float, ...]
    offset_y: tuple[float, ...]
    tube_halfwidth_x: float
    tube_halfwidth_y: float
    exits: tuple[bool, ...]
    method: str = ""
    """The controller of the landing where a campaign compares methods."""


def _exits(result: LandingResult, tubes: Mapping[str, AxisTube], tol: float = 1e-9) -> list[bool]:
    out = []
    for prev, nxt in itertools.pairwise(result.steps):
        bad = False
        for a, t in tubes.items():
            z = prev.z.get(a)
            if z is not None and len(z) >= 2:
                bad |= bool(np.any(t.E.A @ (np.asarray(nxt.x[a]) - np.asarray(z[1])) > t.E.b + tol))
        out.append(bad)
    return [*out, False]


def trace_landing(
    cfg: Config,
    tubes: Mapping[str, AxisTube],
    dN: str,
    offset: tuple[float, float, float],
    seed: int,
    delay: str = "none",
    initial_tube_scale: float = 1.0,
) -> LandingTrace:
    """One RotorPy landing with its tube offsets (:class:`LandingTrace`), for the Table IV report.

    The landing runs with :func:`initial_tube` of ``initial_tube_scale``; offsets, half-widths and tube
    exits are measured against the full tubes.
    """
    run = run_config(cfg, LandingParams("trace", dN, delay, offset), seed)
    res = run_landing(run, initial_tube(tubes, initial_tube_scale), initial_offset=np.array(offset))

    def off(s, a: str) -> float:
        z = s.z.get(a)
        return float(s.x[a][0] - z[0][0]) if z is not None else math.nan

    td = res.touchdown
    return LandingTrace(
        dN=dN,
        seed=seed,
        outcome=res.outcome.value,
        position_error=td.position_error if td else math.nan,
        t=tuple(float(s.t) for s in res.steps),
        N=tuple(int(s.N) for s in res.steps),
        offset_x=tuple(off(s, "x") for s in res.steps),
        offset_y=tuple(off(s, "y") for s in res.steps),
        tube_halfwidth_x=float(tubes["x"].E_bounds()[1][0]),
        tube_halfwidth_y=float(tubes["y"].E_bounds()[1][0]),
        exits=tuple(_exits(res, tubes)),
    )


@dataclass
class _Context:
    base: Config
    tubes: Mapping[str, AxisTube]
    pilots: PilotPool


def _setup(shared: tuple[Config, Mapping[str, AxisTube], float]) -> _Context:
    cfg, tubes, scale = shared
    return _Context(cfg, tubes, PilotPool(initial_tube(tubes, scale)))


def _run(ctx: _Context, task: Task) -> LandingRun:
    p: LandingParams = task.params
    res = ctx.pilots.land(run_config(ctx.base, p, task.seed), np.array(p.offset))
    return landing_row(task, res, ctx.tubes)


def landing_row(task: Task, res: LandingResult, tubes: Mapping[str, AxisTube]) -> LandingRun:
    """The row of ``task`` from its landing; tube exits against ``tubes``."""
    p: LandingParams = task.params
    td = res.touchdown
    st = res.solve_times * 1e3
    status = [s.status for s in res.steps]
    arrival = next((s.t for s in res.steps if s.N == 1), math.nan)
    nan = math.nan
    return LandingRun(
        index=task.index,
        seed=task.seed,
        group=p.group,
        dN=p.dN,
        delay=p.delay,
        start_x=p.offset[0],
        start_y=p.offset[1],
        start_z=p.offset[2],
        outcome=res.outcome.value,
        success=res.success,
        landing_time=td.time if td else nan,
        position_error=td.position_error if td else nan,
        normal_speed=td.normal_speed if td else nan,
        tangential_speed=td.tangential_speed if td else nan,
        attitude_error_deg=math.degrees(td.attitude_error) if td else nan,
        total_cost=res.cumulative_cost,
        steps=len(res.steps),
        fallback_steps=sum(s != "optimal" for s in status),
        safe_input_steps=sum(s == "safe-input" for s in status),
        tube_exits=tube_exits(res, tubes),
        arrival_time=arrival,
        first_horizon=int(res.horizons[0]) if len(res.horizons) else 0,
        solve_ms_median=float(np.median(st)) if st.size else nan,
        solve_ms_max=float(st.max()) if st.size else nan,
        reasons=";".join(res.reasons) if res.touchdown is not None else res.outcome.value,
    )


KERNEL = Kernel(setup=_setup, run=_run)


def error_run(task: Task, rec: RunRecord) -> LandingRun:
    """The row of a run that raised."""
    p: LandingParams = task.params
    nan = math.nan
    return LandingRun(
        task.index,
        task.seed,
        p.group,
        p.dN,
        p.delay,
        *p.offset,
        "error",
        False,
        nan,
        nan,
        nan,
        nan,
        nan,
        nan,
        0,
        0,
        0,
        0,
        nan,
        0,
        nan,
        nan,
        "error",
        rec.error,
    )


def rows_of(tasks: list[Task], recs: tuple[RunRecord, ...]) -> tuple[LandingRun, ...]:
    """Rows in task order, failed runs included."""
    return tuple(r.row if r.ok else error_run(t, r) for t, r in zip(tasks, recs))
