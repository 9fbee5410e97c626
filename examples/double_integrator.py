"""The paper's Fig. 2 and a Fig. 3 analogue: robust VH-MPC, VH-MPC and nominal MPC on a double integrator.

Run: ``python examples/double_integrator.py [OUT_DIR]`` (the same as ``rvhmpc example double-integrator``).
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from rvhmpc.experiments import double_integrator as di


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    ex = di.double_integrator_example()
    runs = di.simulate(ex, seed=0)
    for name, run in runs.items():
        logging.info("%-14s reached=%s infeasible_at=%s", name, run.reached, run.infeasible_at)
    di.plot_fig2(ex, runs, out / "fig2_double_integrator.png")
    di.plot_cost_maps({g: di.cost_map(g) for g in (0.05, 0.5, 5.0)}, out / "fig3_cost_per_horizon.png")
    logging.info("figures in %s", out)


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/double-integrator"))
