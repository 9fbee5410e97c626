"""Wall time of ``rvhmpc experiment table2`` (the Table II campaign) on this machine.

Usage::

    python benchmarks/bench_experiments.py [--runs 1000] [--workers 2] [--scheduler processes]
        [--out docs/results/table2]

Times the campaign for one dN (dN = 1) and for the whole table (dN in {0, 1, 2, 4, 10, all}), each from a
cold start of the workers, and prints the wall times beside the targets (< 60 s for one dN and < 5 min for
the table with 1000 runs per dN on 2 cores) and the per-run cost relative to the one-dN campaign measured
in the same run. ``--out`` also writes the whole table's report there.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import time

from rvhmpc.config import load_config
from rvhmpc.experiments.paper import ExperimentRequest
from rvhmpc.experiments.paper.table2 import Table2Settings, run_table2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default="processes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="write the whole table's report here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    cfg = load_config()
    req = ExperimentRequest(cfg, args.runs, args.seed, args.scheduler, args.workers, progress=False)
    rows = []
    for label, dNs, target in (("one dN (1)", ("1",), 60.0), ("whole table", Table2Settings().dNs, 300.0)):
        t0 = time.perf_counter()
        res = run_table2(req, dataclasses.replace(Table2Settings(), dNs=dNs))
        wall = time.perf_counter() - t0
        n = len(res.runs)
        rows.append((label, n, wall, target, res))
        print(f"{label:<12} {n:>6} runs  {wall:7.1f} s  ({1e3 * wall / n:6.1f} ms/run, target < {target:.0f} s: "
              f"{'met' if wall < target else 'MISSED'})", flush=True)
    base = rows[0][2] / rows[0][1]
    print(f"per-run cost of the whole table relative to dN = 1 alone: {rows[1][2] / rows[1][1] / base:.2f}x")
    for r in rows[1][4].rows:
        print(f"  dN {r.dN:>3}: step solve {r.solve_ms.fmt(3)} ms over {r.solve_ms.n} steps")
    if args.out:
        from rvhmpc.report.experiment_report import write_experiment_report

        write_experiment_report("table2", rows[1][4], args.out)
        print(f"report written to {args.out}")


if __name__ == "__main__":
    main()
