"""rvhmpc: robust variable-horizon tube MPC for landing a multirotor UAV on a moving platform.

The public API, by stage of the data flow (config -> tubes -> controller -> plant -> result):

>>> import rvhmpc
>>> cfg = rvhmpc.load_config()                           # every parameter, from the packaged TOML
>>> tubes = rvhmpc.design_tubes(cfg)                     # doctest: +SKIP
>>> mpc = rvhmpc.RobustVHMPC.from_tubes(tubes, cfg.mpc)  # doctest: +SKIP
>>> result = rvhmpc.run_landing(cfg)                     # doctest: +SKIP

Submodules: :mod:`rvhmpc.config`, :mod:`rvhmpc.sets`, :mod:`rvhmpc.models`, :mod:`rvhmpc.tube`,
:mod:`rvhmpc.mpc`, :mod:`rvhmpc.control`, :mod:`rvhmpc.platform`, :mod:`rvhmpc.plants`,
:mod:`rvhmpc.mission`, :mod:`rvhmpc.experiments`, :mod:`rvhmpc.report`. Importing this package has no
side effects and imports nothing heavy: every name below is loaded on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

_LAZY = {
    # configuration
    "Config": "rvhmpc.config",
    "load_config": "rvhmpc.config",
    # offline design
    "AxisTube": "rvhmpc.tube",
    "design_tubes": "rvhmpc.tube",
    "cached_tubes": "rvhmpc.tube",
    "load_tubes": "rvhmpc.tube",
    "save_tubes": "rvhmpc.tube",
    # online control
    "RobustVHMPC": "rvhmpc.mpc",
    "StepResult": "rvhmpc.mpc",
    "StepStatus": "rvhmpc.mpc",
    "UAVController": "rvhmpc.control",
    "LandingPilot": "rvhmpc.mission",
    # shared value types
    "VehicleState": "rvhmpc.types",
    "Command": "rvhmpc.types",
    "DeckState": "rvhmpc.types",
    "DeckMeasurement": "rvhmpc.types",
    # simulation
    "simulate": "rvhmpc.experiments.simulate",
    "run_landing": "rvhmpc.experiments.landing",
    "LandingResult": "rvhmpc.mission",
    "LandingOutcome": "rvhmpc.mission",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rvhmpc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
