"""How a flight of the bridge ends: its phases, its outcome and the error for unusable input."""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Any

from rvhmpc.bridge.supervisor import Violation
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
        The bridge's estimate: the last state before contact against the deck estimate at its time.
    failed_criteria : tuple of str
    timing : dict
        :meth:`TimingStats.summary`.
    """

    outcome: FlyOutcome
    message: str
    abort: Violation | None = None
    safe_mode_confirmed: bool | None = None
    touchdown: TouchdownReport | None = None
    failed_criteria: tuple[str, ...] = ()
    timing: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """0 landed, 1 anything else."""
        return 0 if self.outcome is FlyOutcome.LANDED else 1

    def as_dict(self) -> dict[str, Any]:
        td = self.touchdown
        return {
            "outcome": self.outcome.value,
            "message": self.message,
            "exit_code": self.exit_code,
            "abort": None if self.abort is None else self.abort.as_dict(),
            "safe_mode_confirmed": self.safe_mode_confirmed,
            "failed_criteria": list(self.failed_criteria),
            "touchdown": None
            if td is None
            else {
                "time_s": td.time,
                "position_error_m": td.position_error,
                "normal_speed_mps": td.normal_speed,
                "tangential_speed_mps": td.tangential_speed,
                "attitude_error_deg": math.degrees(td.attitude_error),
            },
            "timing": self.timing,
        }
