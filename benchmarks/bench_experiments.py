"""Wall time of ``rvhmpc experiment table2`` (the Table II campaign) on this machine, against the old loop.

Usage::

    python benchmarks/bench_experiments.py [--runs 1000] [--workers 2] [--scheduler processes]
        [--skip-simulate] [--skip-table] [--simulate-table] [--out DIR]

Times, each from a cold start of the workers and in this order:

1. the baseline: the analytical loop the campaign used before it went through the pilot (the horizon
   search stepped on the exact axis states of eq. (11) with a constant reference, no pilot, no plant
   object, no records), for dN = 1, on the same runner;
2. ``table2`` for dN = 1 with every landing through :func:`~rvhmpc.experiments.simulate.simulate` and a
   reused pilot (``Table2Settings(simulate_all=True)``), unless ``--skip-simulate``;
3. ``table2`` for dN = 1 (the fast path: the reused pilot's controller on the plant, the same landings);
4. ``table2`` for the whole table (dN in {0, 1, 2, 4, 10, all}), unless ``--skip-table``; with
   ``--simulate-table`` also the whole table through ``simulate`` (about 4x longer).

It prints the wall times beside the targets (< 60 s for one dN and < 5 min for the table with 1000 runs per
dN on 2 cores), the cost per run relative to the baseline measured in the same run, and the machine's load
(the machine is shared: compare the ratio, not the seconds, across days). ``--out`` writes the report of
the last campaign there.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import time

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.control import flat_tilt_reference
from rvhmpc.experiments.paper import ExperimentRequest
from rvhmpc.experiments.paper.table2 import (
    Table2Settings,
    deck_normal,
    run_table2,
    start_offset,
    table2_config,
)
from rvhmpc.experiments.runner import Kernel, Task, make_tasks, run_tasks, spawn_seeds
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus
from rvhmpc.platform import landing_reference, make_deck, sample_states
from rvhmpc.tube import cached_tubes

T_MAX_STEPS = 100


def _old_setup(shared):
    cfg, tubes = shared
    deck = make_deck(cfg)
    ref = landing_reference(
        sample_states(deck, 0.0, cfg.mpc.dt, cfg.mpc.N_max), cfg.mpc.v_z_land, cfg.vehicle.gear_height
    )
    rx, ry = flat_tilt_reference(ref)
    ctl = RobustVHMPC.from_tubes(tubes, cfg.mpc)
    ctl.step({"x": np.zeros(3), "y": np.zeros(3), "z": np.array([1.0, 0.0])}, {"x": rx, "y": ry, "z": ref.z})
    return ctl, tubes, {"x": rx, "y": ry, "z": ref.z}, np.asarray(deck.state(0.0).position)


def _old_run(ctx, task: Task) -> int:
    """The baseline: one analytical landing (horizon search + exact ZOH axes, arrival at N* = 1)."""
    ctl, tubes, ref, deck_p = ctx
    ctl.reset()
    for solver in ctl.solvers.values():
        solver.reset_warm_start()
    rng = task.rng()
    p0 = deck_p + np.asarray(task.params, float)
    x = {"x": np.array([p0[0], 0.0, 0.0]), "y": np.array([p0[1], 0.0, 0.0]), "z": np.array([p0[2], 0.0])}
    for k in range(T_MAX_STEPS):
        res = ctl.step(x, ref)
        x = {
            a: t.A @ x[a] + t.B[:, 0] * res.u[a][0] + t.W.G @ (rng.uniform(-1.0, 1.0, t.W.dim) * t.W.w_max)
            for a, t in tubes.items()
        }
        if res.N == 1 and res.status is StepStatus.OPTIMAL:
            return k + 1
    return T_MAX_STEPS


def _baseline(cfg, tubes, runs: int, seed: int, scheduler: str, workers: int) -> float:
    s = Table2Settings()
    seeds = spawn_seeds(seed, runs)
    n = deck_normal(cfg)
    feet = cfg.vehicle.foot_points
    tasks = make_tasks([start_offset(np.random.default_rng(sd), s, n, feet) for sd in seeds], seeds)
    t0 = time.perf_counter()
    recs = run_tasks(
        Kernel(_old_setup, _old_run),
        tasks,
        (cfg, tubes),
        scheduler=scheduler,
        workers=workers,
        progress=False,
        label="baseline",
    )
    wall = time.perf_counter() - t0
    if not all(r.ok for r in recs):
        raise RuntimeError(f"baseline: a run raised: {next(r.error for r in recs if not r.ok)}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default="processes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-simulate", action="store_true", help="do not time the simulate() path")
    ap.add_argument("--skip-table", action="store_true", help="do not time the whole table")
    ap.add_argument(
        "--simulate-table", action="store_true", help="also time the whole table through simulate()"
    )
    ap.add_argument("--out", help="write the last campaign's report here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    base = load_config()
    cfg = dataclasses.replace(table2_config(base), mpc=dataclasses.replace(base.mpc, dN=1))
    tubes = cached_tubes(cfg)
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores", flush=True)
    old = _baseline(cfg, tubes, args.runs, args.seed, args.scheduler, args.workers)
    print(
        f"{'baseline (old loop), dN 1':<30} {args.runs:>6} runs  {old:7.1f} s  "
        f"({1e3 * old / args.runs:6.1f} ms/run)",
        flush=True,
    )
    req = ExperimentRequest(base, args.runs, args.seed, args.scheduler, args.workers, progress=False)
    one = Table2Settings(dNs=("1",))
    cases = (
        []
        if args.skip_simulate
        else [("table2 via simulate, dN 1", dataclasses.replace(one, simulate_all=True), 60.0)]
    )
    cases.append(("table2, dN 1", one, 60.0))
    if not args.skip_table:
        cases.append(("table2, whole table", Table2Settings(), 300.0))
    if args.simulate_table:
        cases.append(("table2 via simulate, table", Table2Settings(simulate_all=True), 300.0))
    res = None
    for label, settings, target in cases:
        t0 = time.perf_counter()
        res = run_table2(req, settings)
        wall = time.perf_counter() - t0
        n = len(res.runs)
        print(
            f"{label:<30} {n:>6} runs  {wall:7.1f} s  ({1e3 * wall / n:6.1f} ms/run, "
            f"{wall / n / (old / args.runs):.1f}x "
            f"the baseline per run; target < {target:.0f} s: {'met' if wall < target else 'MISSED'})",
            flush=True,
        )
        for r in res.rows:
            print(
                f"  dN {r.dN:>3}: {r.arrived}/{r.runs} arrived, step solve median {r.solve_ms_median:.3f} "
                "ms, "
                f"mean {r.solve_ms.fmt(3)} ms over {r.solve_ms.n} steps"
            )
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")
    if args.out and res is not None:
        from rvhmpc.report.experiment_report import write_experiment_report

        write_experiment_report("table2", res, args.out)
        print(f"report written to {args.out}")


if __name__ == "__main__":
    main()
