"""RotorPy landing campaigns (Table IV, the hardware case): one :func:`run_landing` per task, one row each.

Each task holds the scenario of its run (dN, delay, deck, start); the worker context is the config, the
tubes (designed once in the driver, shipped once per worker) and an optional diagnostic scaling of the
initial-constraint set (:func:`initial_tube`). Besides the touchdown figures a row
carries diagnostics of where an error comes from (:func:`tube_exits`, the plan's arrival time).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.landing import LandingResult, run_landing
from rvhmpc.experiments.paper.common import parse_dN
from rvhmpc.experiments.runner import Kernel, RunRecord, Task
from rvhmpc.sets import Polytope
from rvhmpc.tube.design import AxisTube

__all__ = ["KERNEL", "LandingParams", "LandingRun", "error_run", "initial_tube", "rows_of", "tube_exits"]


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
    deck_kind : str
        ``deck.kind``.
    """

    group: str
    dN: str
    delay: str
    offset: tuple[float, float, float]
    deck_kind: str = "table_iii"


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


def tube_exits(result: LandingResult, tubes: Mapping[str, AxisTube], tol: float = 1e-9) -> int:
    """Steps k whose next axis state x(k+1) lies outside z_k(1) + E on some axis (Prop. 1's premise)."""
    n = 0
    steps = result.steps
    for prev, nxt in itertools.pairwise(steps):
        out = False
        for a, t in tubes.items():
            z = prev.z.get(a)
            if z is None or len(z) < 2:
                continue
            e = np.asarray(nxt.x[a]) - np.asarray(z[1])
            out |= bool(np.any(t.E.A @ e > t.E.b + tol))
        n += out
    return n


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


def _setup(shared: tuple[Config, Mapping[str, AxisTube], float]) -> tuple[Config, Mapping[str, AxisTube], dict]:
    cfg, tubes, scale = shared
    return cfg, tubes, initial_tube(tubes, scale)


def _run(ctx: tuple[Config, Mapping[str, AxisTube], dict], task: Task) -> LandingRun:
    base, tubes, run_tubes = ctx
    p: LandingParams = task.params
    cfg = dataclasses.replace(
        base,
        mpc=dataclasses.replace(base.mpc, dN=parse_dN(p.dN)),
        deck=dataclasses.replace(base.deck, kind=p.deck_kind),
        scenario=dataclasses.replace(base.scenario, plant="rotorpy", delay=p.delay, seed=task.seed % 2**32),
    )
    res = run_landing(cfg, run_tubes, initial_offset=np.array(p.offset))
    td = res.touchdown
    st = res.solve_times * 1e3
    status = [s.status for s in res.steps]
    arrival = next((s.t for s in res.steps if s.N == 1), math.nan)
    nan = math.nan
    return LandingRun(
        index=task.index, seed=task.seed, group=p.group, dN=p.dN, delay=p.delay,
        start_x=p.offset[0], start_y=p.offset[1], start_z=p.offset[2],
        outcome=res.outcome.value, success=res.success,
        landing_time=td.time if td else nan, position_error=td.position_error if td else nan,
        normal_speed=td.normal_speed if td else nan, tangential_speed=td.tangential_speed if td else nan,
        attitude_error_deg=math.degrees(td.attitude_error) if td else nan,
        total_cost=res.cumulative_cost, steps=len(res.steps),
        fallback_steps=sum(s != "optimal" for s in status), safe_input_steps=sum(s == "safe-input" for s in status),
        tube_exits=tube_exits(res, tubes), arrival_time=arrival,
        first_horizon=int(res.horizons[0]) if len(res.horizons) else 0,
        solve_ms_median=float(np.median(st)) if st.size else nan, solve_ms_max=float(st.max()) if st.size else nan,
        reasons=";".join(res.reasons) if res.touchdown is not None else res.outcome.value,
    )


KERNEL = Kernel(setup=_setup, run=_run)


def error_run(task: Task, rec: RunRecord) -> LandingRun:
    """The row of a run that raised."""
    p: LandingParams = task.params
    nan = math.nan
    return LandingRun(task.index, task.seed, p.group, p.dN, p.delay, *p.offset, "error", False, nan, nan, nan, nan,
                      nan, nan, 0, 0, 0, 0, nan, 0, nan, nan, "error", rec.error)


def rows_of(tasks: list[Task], recs: tuple[RunRecord, ...]) -> tuple[LandingRun, ...]:
    """Rows in task order, failed runs included."""
    return tuple(r.row if r.ok else error_run(t, r) for t, r in zip(tasks, recs))
