"""The envelope campaign of issue 9 plugs in here: scenarios -> tasks -> rows, on the shared runner.

Interface (what the envelope module provides, then ``install_envelope(...)``):

- ``scenarios(cfg, runs, seed) -> list of (name, Config, offset)``: one entry per run, each a complete
  config (deck phase, wind, noise, delay already set) and its start [m]; draw random settings from
  ``spawn_seeds(seed, runs)`` so a run depends only on the seed and its index;
- the runs go through :func:`rvhmpc.experiments.runner.run_tasks` with the RotorPy kernel of
  :mod:`rvhmpc.experiments.paper.rotorpy_runs` (one :func:`run_landing` per task, tubes shipped once),
  or a kernel of its own (``Kernel(setup, run)``) returning frozen-dataclass rows;
- ``summarize(rows) -> result``: a frozen dataclass (the rows, the per-scenario table), which the report
  layer writes like any other experiment (``results.json``, ``runs.csv``, ``report.md``).

Until a campaign is installed, ``rvhmpc experiment envelope`` exits 2 with a message saying so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rvhmpc.errors import ConfigError
from rvhmpc.experiments.paper import Experiment, ExperimentRequest, register_experiment

__all__ = ["EXPERIMENT", "EnvelopeNotInstalled", "install_envelope"]


@dataclass(frozen=True)
class EnvelopeNotInstalled:
    """Placeholder result type of the envelope hook before a campaign is installed."""

    message: str


def _not_installed(req: ExperimentRequest) -> Any:
    raise ConfigError(
        "experiment envelope: no envelope campaign is installed yet (issue 9); it registers itself with "
        "rvhmpc.experiments.paper.envelope.install_envelope(run, result_type)"
    )


EXPERIMENT = Experiment(
    name="envelope",
    summary="Issue 9's envelope campaign (deck phase, Stewart deck, wind, noise, delay): a registered hook",
    result_type=EnvelopeNotInstalled,
    run=_not_installed,
)


def install_envelope(run: Callable[[ExperimentRequest], Any], result_type: type, summary: str | None = None) -> None:
    """Install the envelope campaign: ``run(request) -> result`` (module docstring)."""
    register_experiment(
        Experiment("envelope", summary or EXPERIMENT.summary, result_type, run), replace=True
    )
