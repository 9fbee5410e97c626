"""Land the X500 on the hardware experiment's Stewart platform (pure pitch, 15 deg, 7 s period).

Run: ``python examples/land_stewart_platform.py [OUT_DIR]``. Shows the library API end to end:
config -> tubes -> landing -> report.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
from pathlib import Path

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.experiments.landing import run_landing
from rvhmpc.report.landing_report import write_landing_report
from rvhmpc.tube import cached_tubes


def main(out: Path) -> int:
    cfg = load_config()
    cfg = dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, kind="stewart_pitch"))
    try:
        import rotorpy  # noqa: F401
    except ImportError:  # the linear plant needs no simulator
        cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant="linear"))
    tubes = cached_tubes(cfg)
    # The experiments started 0.75-1.4 m above the platform.
    result = run_landing(cfg, tubes, initial_offset=np.array([1.0, -0.3, 1.2]))
    logging.info("%s: %s", result.outcome.value, result.message)
    write_landing_report(result, out)
    logging.info("report in %s", out)
    return 0 if result.success else 1  # a landing out of the [touchdown] tolerances is a failure


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/stewart")))
