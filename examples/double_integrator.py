"""The paper's Fig. 2 and a Fig. 3 analogue: robust VH-MPC, VH-MPC and nominal MPC on a double integrator.

Run: ``python examples/double_integrator.py [OUT_DIR]`` (the same as ``rvhmpc example double-integrator``).
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from rvhmpc.experiments import double_integrator as di
from rvhmpc.report.double_integrator_figures import write_example_report


def main(out: Path) -> int:
    ex = di.double_integrator_example()
    runs = di.simulate_example(ex, seed=0)
    for name, run in runs.items():
        logging.info("%-14s reached=%s infeasible_at=%s", name, run.reached, run.infeasible_at)
    write_example_report(ex, runs, {g: di.cost_map(g) for g in (0.05, 0.5, 5.0)}, out)
    logging.info("figures in %s", out)
    # Fig. 2's claim: robust VH-MPC reaches the target, VH-MPC loses feasibility, nominal MPC misses it
    rob, plain, nominal = runs["robust VH-MPC"], runs["VH-MPC"], runs["nominal MPC"]
    ok = rob.reached and rob.infeasible_at is None and plain.infeasible_at is not None and not nominal.reached
    return 0 if ok else 1


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/double-integrator")))
