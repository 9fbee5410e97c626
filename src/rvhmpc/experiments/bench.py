"""``rvhmpc bench``: per-step solve time of the horizon search on a replayed landing, three solver paths.

What is measured: seeded closed-loop landings (RotorPy if installed, else the linear plant) are
recorded once (axis states x(k) and references r(k + j)); every row then replays those steps.
- ``fast``: the whole controller step of :class:`RobustVHMPC` with the fast layer (3 axes, the
  horizon search of eq. 7g with its own window evolution for the given dN), timed per step;
- ``reference``: the Clarabel path solving the same candidate horizons per step (3 axes);
- ``cvxpy``: what many users would write: one cvxpy problem per horizon and axis, built once with
  parameters for x and r, solved by OSQP (a naive but fair baseline, warm-started by OSQP itself).
The candidate sets for ``reference`` and ``cvxpy`` are the ones the fast run evaluated at each step, so
all three solve the same QPs. Slow paths are timed on an evenly spaced subset of the steps
(``max_slow_steps``). Ratios are against ``fast`` measured in the same run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config, load_config
from rvhmpc.mpc.reference import ReferenceSolver, check_inputs
from rvhmpc.mpc.types import AxisQP, HorizonSolution
from rvhmpc.mpc.vhmpc import RobustVHMPC
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube

__all__ = ["BenchRow", "CvxpySolver", "record_replay", "run_bench", "run_bench_cli"]

log = logging.getLogger(__name__)

DN_VALUES: tuple[int | str, ...] = (0, 1, 2, 4, 10, "all")


class CvxpySolver:
    """The naive baseline: cvxpy + OSQP, one parametrised problem per horizon, built on first use.

    Parameters
    ----------
    qp : AxisQP
    solver : str
        cvxpy solver name (default "OSQP").
    """

    def __init__(self, qp: AxisQP, solver: str = "OSQP") -> None:
        self.qp = qp
        self.solver = solver
        self._problems: dict[int, tuple] = {}

    def _build(self, N: int) -> tuple:
        import cvxpy as cp

        qp = self.qp
        n, m = qp.n, qp.m
        x = cp.Parameter(n)
        r = cp.Parameter((N + 1, n))
        z = cp.Variable((N + 1, n))
        v = cp.Variable((N, m))
        Lq = np.linalg.cholesky(qp.Q + 1e-12 * np.eye(n))
        Lr = np.linalg.cholesky(qp.R)
        cons = [qp.E_H @ x - qp.E_H @ z[0] <= qp.E_h, z[N] == r[N]]
        cons.append(z[1:].T == qp.A @ z[:-1].T + qp.B @ v.T)
        fin = np.isfinite(qp.z_hi)
        if fin.any():
            idx = np.flatnonzero(fin)
            cons += [z[:-1, idx] <= np.tile(qp.z_hi[idx], (N, 1)), z[:-1, idx] >= np.tile(qp.z_lo[idx], (N, 1))]
        cons += [v <= np.tile(qp.v_hi, (N, 1)), v >= np.tile(qp.v_lo, (N, 1))]
        cost = cp.sum_squares((z - r) @ Lq) + cp.sum_squares(v @ Lr)
        prob = cp.Problem(cp.Minimize(cost), cons)
        return prob, x, r, z, v

    def solve(self, x: NDArray[np.float64], r: NDArray[np.float64], horizons: Sequence[int]) -> list[HorizonSolution]:
        x, r, hs = check_inputs(self.qp, x, r, horizons)
        out = []
        for N in hs:
            if N not in self._problems:
                self._problems[N] = self._build(N)
            prob, xp, rp, z, v = self._problems[N]
            xp.value, rp.value = x, r[: N + 1]
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():  # OSQP's "inaccurate" is part of what this baseline is
                    warnings.simplefilter("ignore", UserWarning)
                    prob.solve(solver=self.solver, warm_start=True)
                status = prob.status
            except Exception as exc:  # a naive user's code would see this as a failure
                status = f"error: {exc}"
            dt = time.perf_counter() - t0
            if status in ("optimal", "optimal_inaccurate") and z.value is not None:
                out.append(HorizonSolution(N, True, float(prob.value), z.value, v.value, status, dt))
            else:
                out.append(HorizonSolution(N, False, float("inf"), None, None, str(status), dt))
        return out


@dataclass(frozen=True)
class BenchRow:
    """One row of the benchmark (per control step, 3 axes)."""

    solver: str
    dN: int | str
    horizons: float
    qps: float
    steps: int
    median_ms: float
    p99_ms: float
    max_ms: float
    ratio_to_fast: float


def record_replay(cfg: Config, tubes: Mapping[str, AxisTube], n_landings: int = 3, seed: int = 0) -> list[tuple]:
    """States and references of seeded closed-loop landings (Table III starts), as (x, r) per step."""
    from rvhmpc.experiments.campaign import table_iii_offsets
    from rvhmpc.experiments.landing import run_landing

    try:
        import rotorpy  # noqa: F401

        plant = "rotorpy"
    except ImportError:
        plant = "linear"
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant=plant))
    steps = []
    for i, off in enumerate(table_iii_offsets(seed, n_landings)):
        c = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, seed=seed + i))
        res = run_landing(c, tubes, initial_offset=np.array(off))
        steps += [(s.x, s.ref) for s in res.steps]
    log.info("replay: %d steps from %d %s landings", len(steps), n_landings, plant)
    return steps


def _stats(times_s: Sequence[float]) -> tuple[float, float, float]:
    t = np.asarray(times_s) * 1e3
    return float(np.median(t)), float(np.percentile(t, 99)), float(np.max(t))


def run_bench(
    cfg: Config,
    tubes: Mapping[str, AxisTube],
    replay: Sequence[tuple],
    dN_values: Sequence[int | str] = DN_VALUES,
    max_slow_steps: int = 40,
    repeats: int = 2,
) -> tuple[list[BenchRow], dict]:
    """Time the three solver paths on ``replay`` for each dN; returns the rows and extra figures."""
    qps = {a: AxisQP.from_tube(t, cfg.mpc.N_max) for a, t in tubes.items()}
    u_max = {a: t.u_max for a, t in tubes.items()}
    rows: list[BenchRow] = []
    slow_idx = np.unique(np.linspace(0, len(replay) - 1, min(max_slow_steps, len(replay))).astype(int))
    ref_solvers = {a: ReferenceSolver(qp) for a, qp in qps.items()}
    cvx_solvers = {a: CvxpySolver(qp) for a, qp in qps.items()}
    extra: dict = {}
    for dN in dN_values:
        ctl = RobustVHMPC(qps, gamma=cfg.mpc.gamma, dN=None if dN == "all" else int(dN), solver="fast", u_max=u_max)
        times: list[float] = []
        evaluated: list[tuple[int, ...]] = []
        for rep in range(repeats):  # the first pass also warms caches; keep the last pass
            ctl.reset()
            times, evaluated = [], []
            for x, r in replay:
                t0 = time.perf_counter()
                res = ctl.step(x, r)
                times.append(time.perf_counter() - t0)
                evaluated.append(res.evaluated)
        n_h = float(np.mean([len(e) for e in evaluated]))
        med, p99, mx = _stats(times)
        rows.append(BenchRow("fast", dN, n_h, 3 * n_h, len(times), med, p99, mx, 1.0))
        if "fast_bytes" not in extra:
            extra["fast_offline_bytes"] = int(sum(s.nbytes() for s in ctl.solvers.values() if hasattr(s, "nbytes")))
        for name, solvers in (("reference", ref_solvers), ("cvxpy", cvx_solvers)):
            if name == "cvxpy":  # build (and JIT-compile) every problem outside the timed loop
                for i in slow_idx[:1]:
                    for a in qps:
                        solvers[a].solve(replay[i][0][a], replay[i][1][a], range(1, cfg.mpc.N_max + 1))
            st = []
            for i in slow_idx:
                x, r = replay[i]
                t0 = time.perf_counter()
                for a in qps:
                    solvers[a].solve(x[a], r[a], evaluated[i])
                st.append(time.perf_counter() - t0)
            m2, p2, x2 = _stats(st)
            rows.append(BenchRow(name, dN, float(np.mean([len(evaluated[i]) for i in slow_idx])),
                                 3 * float(np.mean([len(evaluated[i]) for i in slow_idx])), len(st), m2, p2, x2,
                                 m2 / med if med > 0 else float("nan")))
        log.info("dN=%s done", dN)
    return rows, extra


def format_rows(rows: Sequence[BenchRow]) -> str:
    """A fixed-width table of the rows."""
    head = f"{'solver':<10}{'dN':>5}{'horizons':>10}{'QPs':>7}{'steps':>7}{'median ms':>11}{'p99 ms':>10}{'max ms':>10}{'x fast':>9}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.solver:<10}{str(r.dN):>5}{r.horizons:>10.1f}{r.qps:>7.1f}{r.steps:>7d}{r.median_ms:>11.3f}"
            f"{r.p99_ms:>10.3f}{r.max_ms:>10.3f}{r.ratio_to_fast:>9.1f}"
        )
    return "\n".join(lines)


def run_bench_cli(args: argparse.Namespace) -> int:
    """``rvhmpc bench [--json FILE] [--quick]``."""
    import sys

    t0 = time.perf_counter()
    cfg = load_config(args.config)
    tubes = cached_tubes(cfg)
    replay = record_replay(cfg, tubes, n_landings=1 if args.quick else 3)
    dns = (1, "all") if args.quick else DN_VALUES
    rows, extra = run_bench(cfg, tubes, replay, dns, max_slow_steps=10 if args.quick else 40)
    sys.stdout.write(format_rows(rows) + "\n")
    sys.stdout.write(f"fast layer offline data (3 axes x {cfg.mpc.N_max} horizons): {extra.get('fast_offline_bytes', 0) / 1e6:.2f} MB\n")
    if args.json:
        payload = {
            "rows": [dataclasses.asdict(r) for r in rows],
            "replay_steps": len(replay),
            "fast_offline_bytes": extra.get("fast_offline_bytes"),
            "wall_time_s": time.perf_counter() - t0,
        }
        Path(args.json).write_text(json.dumps(payload, indent=1))
        sys.stdout.write(f"rows written to {args.json}\n")
    return 0
