"""How a flight of the bridge ends: its phases, its outcome and the error for unusable input."""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Any

from rvhmpc.bridge.supervisor import Violation
from rvhmpc.bridge.touchdown import touchdown_to_dict
from rvhmpc.errors import RvhmpcError
from rvhmpc.plants.touchdown import TouchdownReport

__all__ = ["BridgeInputError", "FlyOutcome", "FlyResult", "Phase"]


class BridgeInputError(RvhmpcError, ValueError):
    """The vehicle or the options do not allow a flight (exit code 2: fix the input)."""


class Phase(str, enum.Enum):
    OBSERVE = "observe"
    STREAM = "stream"
    OFFBOARD = "offboard"
    ARM = "arm"
    FLY = "fly"
    TOUCHDOWN = "touchdown"
    ABORT = "abort"
    DONE = "done"


class FlyOutcome(str, enum.Enum):
    LANDED = "landed"
    """Touchdown with every [touchdown] criterion met (by the bridge's own estimate)."""
    TOUCHDOWN_OUT_OF_TOLERANCE = "touchdown-out-of-tolerance"
    """Touched the deck, but a [touchdown] criterion failed."""
    MISSED_DECK = "missed-deck"
    """A foot struck the deck's edge (outside ``deck.size``): a miss."""
    ABORTED = "aborted"
    """The supervisor aborted, the vehicle refused a request, or the operator took over."""


@dataclass(frozen=True)
class FlyResult:
    """How a flight ended.

    Attributes
    ----------
    outcome : FlyOutcome
    message : str
    abort : Violation or None
        The reason of an abort.
    safe_mode_confirmed : bool or None
        After an abort that commanded a mode: whether the vehicle's HEARTBEAT showed it.
    touchdown : TouchdownReport or None
        The bridge's estimate (:mod:`rvhmpc.bridge.touchdown`).
    failed_criteria : tuple of str
        The ``[touchdown]`` criteria the touchdown failed (``off_deck`` for a miss).
    t_engaged : float or None  [s]
        When the landing was engaged (bridge clock).
    time_to_commit : float or None  [s]
        From the engage to the (last) commit of the pilot.
    go_arounds : int
    timing : dict
        :meth:`TimingStats.summary`.
    """

    outcome: FlyOutcome
    message: str
    abort: Violation | None = None
    safe_mode_confirmed: bool | None = None
    touchdown: TouchdownReport | None = None
    failed_criteria: tuple[str, ...] = ()
    t_engaged: float | None = None
    time_to_commit: float | None = None
    go_arounds: int = 0
    timing: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """0 landed, 1 anything else."""
        return 0 if self.outcome is FlyOutcome.LANDED else 1

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view (the flight log's summary line, docs/flight-log.md)."""
        return {
            "outcome": self.outcome.value,
            "message": self.message,
            "exit_code": self.exit_code,
            "abort": None if self.abort is None else self.abort.as_dict(),
            "safe_mode_confirmed": self.safe_mode_confirmed,
            "failed_criteria": list(self.failed_criteria),
            "touchdown": None if self.touchdown is None else touchdown_to_dict(self.touchdown),
            "t_engaged": self.t_engaged,
            "time_to_commit": self.time_to_commit,
            "go_arounds": self.go_arounds,
            "timing": self.timing,
        }
