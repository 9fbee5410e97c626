"""rvhmpc: robust variable-horizon tube MPC for landing a multirotor UAV on a moving platform.

The public API, by stage of the data flow (config -> models -> tube -> controller -> plant -> report):

>>> from rvhmpc import load_config, design_tubes, RobustVHMPC
>>> cfg = load_config()

Submodules: :mod:`rvhmpc.sets`, :mod:`rvhmpc.models`, :mod:`rvhmpc.tube`, :mod:`rvhmpc.mpc`,
:mod:`rvhmpc.control`, :mod:`rvhmpc.platform`, :mod:`rvhmpc.plants`, :mod:`rvhmpc.experiments`.
Importing this package has no side effects and does not import the optional simulators.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "load_config": "rvhmpc.config",
    "Config": "rvhmpc.config",
    "Polytope": "rvhmpc.sets",
    "design_tubes": "rvhmpc.tube",
    "cached_tubes": "rvhmpc.tube",
    "load_tubes": "rvhmpc.tube",
    "save_tubes": "rvhmpc.tube",
    "AxisQP": "rvhmpc.mpc.types",
    "RobustVHMPC": "rvhmpc.mpc.vhmpc",
    "StepResult": "rvhmpc.mpc.vhmpc",
    "StepStatus": "rvhmpc.mpc.vhmpc",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'rvhmpc' has no attribute {name!r}")
