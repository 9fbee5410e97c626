"""How a flight of the bridge ends: its phases, the flight log's summary of its result, and the error for
unusable input.

A flight ends in the one :class:`~rvhmpc.mission.LandingResult` of simulation and flight (outcome and
message from the judge, :mod:`rvhmpc.mission.judge`); :func:`flight_summary` is its summary line in the
flight log (docs/flight-log.md).
"""

from __future__ import annotations

import enum
from typing import Any

from rvhmpc.bridge.touchdown import touchdown_to_dict
from rvhmpc.errors import RvhmpcError
from rvhmpc.mission import LandingResult

__all__ = ["BridgeInputError", "FlightPhase", "flight_summary"]


class BridgeInputError(RvhmpcError, ValueError):
    """The vehicle or the options do not allow a flight (exit code 2: fix the input)."""


class FlightPhase(str, enum.Enum):
    """The bridge's phase of a flight (:mod:`rvhmpc.bridge.fly`); the pilot's own is
    :class:`rvhmpc.mission.Phase`."""

    OBSERVE = "observe"
    STREAM = "stream"
    OFFBOARD = "offboard"
    ARM = "arm"
    FLY = "fly"
    TOUCHDOWN = "touchdown"
    ABORT = "abort"
    DONE = "done"


def flight_summary(result: LandingResult) -> dict[str, Any]:
    """JSON-ready view of a flight's result (the flight log's summary line, docs/flight-log.md).

    ``failed_criteria``: the ``[touchdown]`` criteria a touchdown failed (``off_deck`` for a miss), empty
    without a touchdown.
    """
    td = result.touchdown
    return {
        "outcome": result.outcome.value,
        "message": result.message,
        "exit_code": result.exit_code,
        "abort": None if result.abort is None else result.abort.as_dict(),
        "safe_mode_confirmed": result.safe_mode_confirmed,
        "failed_criteria": list(result.reasons) if td is not None else [],
        "touchdown": None if td is None else touchdown_to_dict(td),
        "t_engaged": result.t_engaged,
        "time_to_commit": result.time_to_commit,
        "go_arounds": result.go_arounds,
        "timing": dict(result.timing),
    }
