"""Sec. V-B: the initial positions from which the first robust VH-MPC problem is feasible.

For a case (deck tilt and velocity, vehicle tilt and velocity) and a variant of the bounds, the start
p0 = r_p(0) + s e_i (r_p(0): the target position, e_i a unit axis) is feasible when some horizon
N in [1, N_max] makes every axis problem of eq. (7) feasible at the first step (the window of the first
step is [1, N_max]). Along each axis the boundaries are found by a scan (0.05 m over +-8 m) then
bisection to 1e-4 m (:func:`feasible_interval`); the line passes through the target, or, for an axis
whose interval does not contain the target, through its middle (:func:`case_ranges`). Tilt states are
the vehicle's Euler angles and the reference tilt the deck's (eq. (11) linearised at hover:
theta ~ pitch, phi ~ roll), the paper's model; positions are relative to the landing target r_p(0),
the deck centre plus ``gear_height`` along the deck normal.

Variants (the investigation of the vertical range, see the report):

- "ours": the packaged bounds (positions unbounded, |v_z| <= 3 m/s, |a_z| <= 5 m/s^2, reference with
  the gear height);
- "deck floor": the nominal plan may not go below the deck (z_p >= deck height, untightened, so the
  lowest start is the deck height minus E's vertical extent);
- "thrust input": the z input is the collective thrust, 0 <= T <= T_max: a_z in [-g, T_max / m - g];
- "paper": deck floor, thrust input, the reference at the deck point itself (gear height 0) and the
  vertical speed bound relaxed to ``paper_vz_max``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config
from rvhmpc.constants import GRAVITY
from rvhmpc.experiments.paper import Experiment, ExperimentRequest
from rvhmpc.experiments.paper.common import config_text, software_versions
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus
from rvhmpc.platform import landing_reference
from rvhmpc.platform.state import DeckState
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube

__all__ = [
    "CASES",
    "EXPERIMENT",
    "VARIANTS",
    "FeasibilityCase",
    "FeasibilityResult",
    "RangeRow",
    "run_feasibility",
]

SCAN_STEP, SCAN_MAX, BISECT_TOL = 0.05, 8.0, 1e-4
VARIANTS = ("ours", "deck floor", "thrust input", "paper")


@dataclass(frozen=True)
class FeasibilityCase:
    """A Sec. V-B case; angles [deg], velocities [m/s], paper ranges [m] per axis (lo, hi)."""

    name: str
    deck_roll_deg: float
    deck_pitch_deg: float
    deck_velocity: tuple[float, float, float]
    uav_roll_deg: float
    uav_pitch_deg: float
    uav_velocity: tuple[float, float, float]
    paper: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


CASES = (
    FeasibilityCase(
        "hover, flat deck",
        0.0,
        0.0,
        (0.0, 0.0, 0.0),
        0.0,
        0.0,
        (0.0, 0.0, 0.0),
        ((-2.93, 2.93), (-2.93, 2.93), (-0.10, 3.47)),
    ),
    FeasibilityCase(
        "moving",
        30.0,
        15.0,
        (1.0, 2.0, 0.5),
        15.0,
        30.0,
        (2.0, -1.0, 0.0),
        ((-3.74, 1.31), (-2.93, 1.92), (-0.10, 3.35)),
    ),
)


@dataclass(frozen=True)
class RangeRow:
    """The feasible interval along one axis (nan: infeasible at the target offset itself)."""

    case: str
    variant: str
    axis: str
    lo: float
    hi: float
    paper_lo: float
    paper_hi: float
    first_horizon_lo: int
    first_horizon_hi: int
    """Horizon chosen at the boundary starts (lo and hi)."""
    infeasible_axes: str = ""
    """When even the target offset is infeasible: the axes infeasible for every horizon."""
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Offset the line passes through (the target, or the middle of an axis' interval not containing it)."""


@dataclass(frozen=True)
class FeasibilityResult:
    """The feasible interval of every (case, variant, axis)."""

    rows: tuple[RangeRow, ...]
    paper_vz_max: float
    wall_time_s: float
    versions: dict[str, str]
    config: str
    """The configuration (TOML) whose bounds and tubes the ranges are of."""


def variant_tubes(
    cfg: Config, tubes: Mapping[str, AxisTube], variant: str, floor: float, paper_vz_max: float
) -> dict[str, AxisTube]:
    """The tubes of ``variant`` (module docstring); ``floor`` is the deck's height (world z) [m]."""
    out = dict(tubes)
    z = tubes["z"]
    e_lo, e_hi = z.E_bounds()
    ke_lo, ke_hi = z.KE_bounds()
    z_lo, z_hi, v_lo, v_hi = z.z_lo.copy(), z.z_hi.copy(), z.v_lo.copy(), z.v_hi.copy()
    if variant in ("deck floor", "paper"):
        z_lo[0] = floor  # the nominal plan stays on or above the deck; the state may dip by E's extent
    if variant in ("thrust input", "paper"):
        a_up = cfg.vehicle.max_thrust / cfg.vehicle.mass - GRAVITY
        v_lo[0], v_hi[0] = -GRAVITY - ke_lo[0], a_up - ke_hi[0]
    if variant == "paper":
        z_lo[1], z_hi[1] = -paper_vz_max - e_lo[1], paper_vz_max - e_hi[1]
    if variant not in VARIANTS:
        raise ValueError(f"variant: expected one of {VARIANTS}, got {variant!r}")
    out["z"] = dataclasses.replace(z, z_lo=z_lo, z_hi=z_hi, v_lo=v_lo, v_hi=v_hi)
    return out


class _Problem:
    """First-step feasibility of one case and variant."""

    def __init__(
        self, cfg: Config, tubes: Mapping[str, AxisTube], case: FeasibilityCase, h_gear: float
    ) -> None:
        dt, N = cfg.mpc.dt, cfg.mpc.N_max
        mpc = dataclasses.replace(cfg.mpc, dN=None)
        self.ctl = RobustVHMPC.from_tubes(tubes, mpc)
        eul = np.radians([case.deck_roll_deg, case.deck_pitch_deg, 0.0])
        vd = np.asarray(case.deck_velocity, float)
        states = [DeckState(j * dt, vd * j * dt, vd, eul, np.zeros(3)) for j in range(N + 1)]
        ref = landing_reference(states, cfg.mpc.v_z_land, h_gear)
        self.r = {"x": ref.x.copy(), "y": ref.y.copy(), "z": ref.z.copy()}
        self.r["x"][:, 2] = eul[1]  # eq. (11) at hover: tilt states are the angles
        self.r["y"][:, 2] = eul[0]
        self.target = ref.position[0]
        self.v = np.asarray(case.uav_velocity, float)
        self.tilt = (math.radians(case.uav_pitch_deg), math.radians(case.uav_roll_deg))

    def _step(self, offset: np.ndarray):
        p = self.target + offset
        x = {
            "x": np.array([p[0], self.v[0], self.tilt[0]]),
            "y": np.array([p[1], self.v[1], self.tilt[1]]),
            "z": np.array([p[2], self.v[2]]),
        }
        self.ctl.reset()
        return self.ctl.step(x, self.r)

    def first_horizon(self, offset: np.ndarray) -> int:
        """N chosen at the first step from ``target + offset`` (0 when infeasible)."""
        res = self._step(offset)
        return res.N if res.status is StepStatus.OPTIMAL else 0

    def infeasible_axes(self, offset: np.ndarray) -> str:
        """Axes infeasible for every horizon from ``target + offset`` ("" when some N is feasible)."""
        res = self._step(offset)
        if res.status is StepStatus.OPTIMAL:
            return ""
        return "".join(a for a, c in res.axis_cost.items() if all(math.isinf(v) for v in c.values()))


def _bisect(prob: _Problem, base: np.ndarray, e: np.ndarray, good: float, bad: float) -> float:
    while abs(bad - good) > BISECT_TOL:
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if prob.first_horizon(base + mid * e) else (good, mid)
    return good


def feasible_interval(prob: _Problem, axis: int, base: np.ndarray) -> tuple[float, float, int, int]:
    """The feasible interval of s for starts ``base + s e_axis``, s in [-SCAN_MAX, SCAN_MAX].

    A scan at ``SCAN_STEP`` finds the runs of feasible starts; the one containing s = 0 (else the
    longest) is refined at both ends by bisection. Returns (lo, hi, N at lo, N at hi); nan when no
    start of the line is feasible, +-inf when the run reaches the end of the scan.
    """
    e = np.zeros(3)
    e[axis] = 1.0
    grid = np.round(np.arange(-SCAN_MAX, SCAN_MAX + SCAN_STEP / 2, SCAN_STEP), 10)
    ok = np.array([prob.first_horizon(base + g * e) > 0 for g in grid])
    if not ok.any():
        return math.nan, math.nan, 0, 0
    runs, i = [], 0
    while i < len(grid):
        if ok[i]:
            j = i
            while j + 1 < len(grid) and ok[j + 1]:
                j += 1
            runs.append((i, j))
            i = j + 1
        else:
            i += 1
    zero = int(np.argmin(np.abs(grid)))
    i, j = next(((i, j) for i, j in runs if i <= zero <= j), max(runs, key=lambda r: r[1] - r[0]))
    lo = -math.inf if i == 0 else _bisect(prob, base, e, grid[i], grid[i - 1])
    hi = math.inf if j == len(grid) - 1 else _bisect(prob, base, e, grid[j], grid[j + 1])
    n_lo = prob.first_horizon(base + (grid[0] if i == 0 else lo) * e)
    n_hi = prob.first_horizon(base + (grid[-1] if j == len(grid) - 1 else hi) * e)
    return float(lo), float(hi), n_lo, n_hi


def case_ranges(prob: _Problem) -> tuple[np.ndarray, list[tuple[float, float, int, int]]]:
    """Intervals along x, y, z through the target; if an axis is infeasible at the target, through the
    middle of its interval instead (the base offset is returned with the intervals)."""
    base = np.zeros(3)
    out = [feasible_interval(prob, i, base) for i in range(3)]
    for i, (lo, hi, _, _) in enumerate(out):
        if math.isfinite(lo) and math.isfinite(hi) and not lo <= 0.0 <= hi:
            base[i] = 0.5 * (lo + hi)
    if base.any():
        out = [feasible_interval(prob, i, base) for i in range(3)]
    return base, out


def run_feasibility(
    req: ExperimentRequest,
    paper_vz_max: float = 4.0,
    cases: tuple[FeasibilityCase, ...] = CASES,
    variants: tuple[str, ...] = VARIANTS,
) -> FeasibilityResult:
    """The Sec. V-B ranges of ``cases`` under ``variants`` (module docstring); ``req.runs`` is ignored."""
    t0 = time.perf_counter()
    cfg = req.cfg
    tubes = cached_tubes(cfg)
    rows = []
    quiet = logging.getLogger("rvhmpc.mpc.vhmpc")
    level, quiet.level = quiet.level, logging.ERROR  # infeasible probes are the point here, not warnings
    for case in cases:
        for variant in variants:
            h = 0.0 if variant == "paper" else cfg.vehicle.gear_height
            prob = _Problem(cfg, variant_tubes(cfg, tubes, variant, 0.0, paper_vz_max), case, h)
            bad = prob.infeasible_axes(np.zeros(3))
            base, intervals = case_ranges(prob)
            for i, (axis, (lo, hi, n_lo, n_hi)) in enumerate(zip("xyz", intervals)):
                rows.append(
                    RangeRow(
                        case.name,
                        variant,
                        axis,
                        base[i] + lo,
                        base[i] + hi,
                        *case.paper[i],
                        n_lo,
                        n_hi,
                        bad,
                        tuple(float(b) for b in base),
                    )
                )
    quiet.setLevel(level)
    return FeasibilityResult(
        tuple(rows), paper_vz_max, time.perf_counter() - t0, software_versions(), config_text(cfg)
    )


EXPERIMENT = Experiment(
    name="feasibility",
    summary="Sec. V-B: initial-position ranges of a feasible first step, by bisection (hover/flat, moving)",
    result_type=FeasibilityResult,
    run=lambda req: run_feasibility(req),
)
