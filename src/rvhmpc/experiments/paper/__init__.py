"""The paper's experiments, one module each, behind one registry (``rvhmpc experiment NAME``).

Every experiment is an :class:`Experiment`: a name, a one-line summary, the result type and a function
``run(request) -> result`` where the result is a frozen dataclass holding the set-up, the seed, one row
per run and the aggregate rows beside the paper's numbers. :func:`get_experiment` looks one up;
:func:`register_experiment` adds one (or replaces a built-in, e.g. through
:func:`rvhmpc.experiments.paper.envelope.install_envelope`).

============  ====================================================================================
table2        Sec. V-A, Table II: linear plant, static 15/30 deg deck, dN in {0, 1, 2, 4, 10, all}
fig3          Fig. 3: cost of every candidate horizon over a landing, several gamma
feasibility   Sec. V-B: initial-position ranges (hover/flat and the moving case), by bisection
table4        Sec. V-C, Table IV: RotorPy, Table III deck and starts, EKF, measured / Pi 5 delays, both
              methods (the paper's controller and ours)
hardware      Sec. V-D: the Stewart platform (pitch 15 deg, 7 s) from 0.75-1.4 m above
envelope      issue 9's envelope campaign: deck phase, Stewart deck, wind, gust, noise, delay (RotorPy)
ablation      envelope scenarios with each departure from the paper switched off in turn (issue 17)
============  ====================================================================================
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError

__all__ = [
    "DEFAULT_SEED",
    "Experiment",
    "ExperimentRequest",
    "experiment_names",
    "get_experiment",
    "register_experiment",
]

#: Campaign seed of the paper's experiments when none is given (the envelope has its own).
DEFAULT_SEED = 0

_MODULES = {
    "table2": "rvhmpc.experiments.paper.table2",
    "fig3": "rvhmpc.experiments.paper.fig3",
    "feasibility": "rvhmpc.experiments.paper.feasibility",
    "table4": "rvhmpc.experiments.paper.table4",
    "hardware": "rvhmpc.experiments.paper.hardware",
    "envelope": "rvhmpc.experiments.paper.envelope",
    "ablation": "rvhmpc.experiments.ablation",
}
_REGISTRY: dict[str, Experiment] = {}


@dataclass(frozen=True)
class ExperimentRequest:
    """How to run an experiment.

    Attributes
    ----------
    cfg : Config
        The base configuration (Table I); each experiment sets its scenario on top.
    runs : int or None
        Runs per configuration (None: the experiment's default, e.g. 1000 per dN for table2).
    seed : int or None
        Campaign seed; run i of a configuration is seeded by ``SeedSequence(seed).spawn(n)[i]``. None:
        the experiment's default (:data:`DEFAULT_SEED`; the envelope campaign has its own).
    scheduler : str
        "processes", "dask" or a Dask address (:func:`rvhmpc.experiments.runner.run_tasks`).
    workers : int or None
        Worker processes (default: the machine's cores).
    progress : bool
        Progress bar / log lines.
    scenarios : tuple of str or None
        Envelope only: the scenarios to run (None: all).
    steps_path : str or None
        Envelope only: write the step log of every run to this JSON file
        (:func:`rvhmpc.experiments.wdata.step_log`, read by ``rvhmpc tube --w-from``).
    method : str or None
        ``--method`` as given (``cfg`` already has it): the experiments that compare methods (table4,
        ablation) run this one alone; None: each its own (table4: both).
    """

    cfg: Config
    runs: int | None = None
    seed: int | None = None
    scheduler: str = "processes"
    workers: int | None = None
    progress: bool = True
    scenarios: tuple[str, ...] | None = None
    steps_path: str | None = None
    method: str | None = None

    def seed_or(self, default: int) -> int:
        """``seed`` or the experiment's ``default``, validated."""
        seed = default if self.seed is None else self.seed
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"--seed: must be an integer >= 0, got {seed!r}")
        return seed

    def n_runs(self, default: int) -> int:
        """``runs`` or ``default``, validated."""
        n = default if self.runs is None else self.runs
        if not isinstance(n, int) or n < 1:
            raise ConfigError(f"--runs: must be an integer >= 1, got {n!r}")
        return n


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes
    ----------
    name : str
    summary : str
    result_type : type
        The frozen dataclass ``run`` returns (used to read ``results.json`` back).
    run : callable ExperimentRequest -> result
    """

    name: str
    summary: str
    result_type: type
    run: Callable[[ExperimentRequest], Any]


def register_experiment(exp: Experiment, *, replace: bool = False) -> None:
    """Add ``exp`` to the registry (``replace=True`` to override a built-in, e.g. the envelope hook)."""
    if exp.name in _REGISTRY and not replace:
        raise ValueError(f"experiment {exp.name!r} is already registered")
    _REGISTRY[exp.name] = exp


def experiment_names() -> tuple[str, ...]:
    """Built-in and registered experiment names."""
    return tuple(dict.fromkeys([*_MODULES, *_REGISTRY]))


def get_experiment(name: str) -> Experiment:
    """The experiment ``name`` (imports its module on first use).

    Raises
    ------
    ConfigError
        Naming the unknown experiment and the known ones.
    """
    if name not in _REGISTRY and name in _MODULES:
        mod = importlib.import_module(_MODULES[name])
        _REGISTRY.setdefault(name, mod.EXPERIMENT)
    if name not in _REGISTRY:
        raise ConfigError(f"experiment: unknown name {name!r}; choose one of {', '.join(experiment_names())}")
    return _REGISTRY[name]
