"""Counters and timers of the fast layer: how horizons were settled and where the time went."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

__all__ = ["SolverStats"]


@dataclass
class SolverStats:
    """Cumulative statistics since the last :meth:`reset` (mutable; one per solver).

    Attributes
    ----------
    counts : collections.Counter
        Events by name (e.g. "verified", "certificate", "daqp", "reach-bound"); see the backends.
    times : dict of str -> float  [s]
        Wall time per stage; the stage names are fixed by the backend (``stages``).
    """

    stages: tuple[str, ...] = ()
    counts: Counter = field(default_factory=Counter)
    times: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.counts.clear()
        self.times = dict.fromkeys(self.stages, 0.0)

    def add_time(self, stage: str, seconds: float) -> None:
        self.times[stage] += seconds
