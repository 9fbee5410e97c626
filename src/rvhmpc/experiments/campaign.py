"""Seeded Monte-Carlo landing campaigns (Sec. V-C, Table IV style): success rate and touchdown errors.

Each run draws its initial hover position from Table III's ranges (x in [2.5, 3.0] m, y in [-1, 0] m,
z = 2.5 m above the deck centre) and a deck phase, from ``numpy.random.SeedSequence(seed).spawn``, so
every campaign re-runs to the same numbers; runs are independent and can go to worker processes.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.landing import LandingOutcome, run_landing
from rvhmpc.tube.design import AxisTube

__all__ = ["CampaignResult", "RunSummary", "run_campaign", "sec5a_offsets", "table_iii_offsets"]

log = logging.getLogger(__name__)

#: Table III: initial UAV position ranges relative to the deck [m].
TABLE_III_X, TABLE_III_Y, TABLE_III_Z = (2.5, 3.0), (-1.0, 0.0), 2.5


@dataclass(frozen=True)
class RunSummary:
    """One run of a campaign."""

    seed: int
    offset: tuple[float, float, float]
    outcome: str
    success: bool
    time: float
    position_error: float
    normal_speed: float
    tangential_speed: float
    attitude_error_deg: float
    cumulative_cost: float
    fallback_steps: int
    median_solve_ms: float


@dataclass(frozen=True)
class CampaignResult:
    """All runs and their aggregate figures."""

    runs: tuple[RunSummary, ...]

    @property
    def success_rate(self) -> float:
        return sum(r.success for r in self.runs) / max(len(self.runs), 1)

    def stats(self) -> dict:
        """Mean and std of the touchdown figures over runs that touched down."""
        td = [r for r in self.runs if math.isfinite(r.position_error)]
        out: dict = {"runs": len(self.runs), "success_rate": self.success_rate, "touchdowns": len(td)}
        for key in ("time", "position_error", "normal_speed", "tangential_speed", "attitude_error_deg", "cumulative_cost"):
            vals = np.array([getattr(r, key) for r in td])
            out[key] = {"mean": float(vals.mean()), "std": float(vals.std()), "max": float(vals.max())} if len(vals) else None
        out["outcomes"] = {o.value: sum(r.outcome == o.value for r in self.runs) for o in LandingOutcome}
        return out


def table_iii_offsets(seed: int, n: int) -> list[tuple[float, float, float]]:
    """``n`` initial offsets drawn uniformly from Table III's ranges."""
    out = []
    for child in np.random.SeedSequence(seed).spawn(n):
        rng = np.random.default_rng(child)
        out.append((float(rng.uniform(*TABLE_III_X)), float(rng.uniform(*TABLE_III_Y)), TABLE_III_Z))
    return out


def sec5a_offsets(seed: int, n: int, normal: np.ndarray, min_clearance: float = 0.4) -> list[tuple[float, float, float]]:
    """``n`` initial offsets of Sec. V-A: 1.0 +- 0.5 m above the target, 1.0 +- 0.5 m horizontal offset
    in a uniform direction, kept only when at least ``min_clearance`` above the (tilted) deck plane."""
    out: list[tuple[float, float, float]] = []
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    while len(out) < n:
        r, a, h = rng.uniform(0.5, 1.5), rng.uniform(0, 2 * np.pi), rng.uniform(0.5, 1.5)
        p = np.array([r * np.cos(a), r * np.sin(a), h])
        if float(normal @ p) >= min_clearance:
            out.append((float(p[0]), float(p[1]), float(p[2])))
    return out


def _one(args: tuple[Config, Mapping[str, AxisTube], int, tuple[float, float, float]]) -> RunSummary:
    cfg, tubes, seed, offset = args
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, seed=seed))
    res = run_landing(cfg, tubes, initial_offset=np.array(offset))
    td = res.touchdown
    nan = float("nan")
    return RunSummary(
        seed=seed,
        offset=offset,
        outcome=res.outcome.value,
        success=res.success,
        time=td.time if td else nan,
        position_error=td.position_error if td else nan,
        normal_speed=td.normal_speed if td else nan,
        tangential_speed=td.tangential_speed if td else nan,
        attitude_error_deg=math.degrees(td.attitude_error) if td else nan,
        cumulative_cost=res.cumulative_cost,
        fallback_steps=sum(s.status != "optimal" for s in res.steps),
        median_solve_ms=float(np.median(res.solve_times) * 1e3) if res.steps else nan,
    )


def run_campaign(
    cfg: Config,
    tubes: Mapping[str, AxisTube],
    n_runs: int = 20,
    seed: int = 0,
    workers: int = 1,
    offsets: Sequence[tuple[float, float, float]] | None = None,
) -> CampaignResult:
    """Run ``n_runs`` seeded landings (initial offsets from Table III unless given)."""
    offsets = list(offsets) if offsets is not None else table_iii_offsets(seed, n_runs)
    jobs = [(cfg, dict(tubes), seed * 1000 + i, off) for i, off in enumerate(offsets)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            runs = list(ex.map(_one, jobs))
    else:
        runs = [_one(j) for j in jobs]
    return CampaignResult(tuple(runs))
