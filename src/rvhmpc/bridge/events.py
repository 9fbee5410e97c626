"""What the flight log records besides the steps' commands: the vehicle's mode changes and STATUSTEXTs,
the pilot's commits and go-arounds, and each step's link record (docs/flight-log.md)."""

from __future__ import annotations

from typing import Any

from rvhmpc.mission import LandingPilot, PilotStep
from rvhmpc.mission import Phase as PilotPhase

__all__ = ["FlightRecorder"]


class FlightRecorder:
    """Turns changes of the vehicle and of the pilot into flight-log events.

    Parameters
    ----------
    log : FlightLogWriter
    """

    def __init__(self, log: Any) -> None:
        self.log = log
        self._mode: str | None = None
        self._pilot_phase = PilotPhase.HOLD

    def vehicle(self, t: float, tel: Any) -> None:
        """A ``mode`` event when the vehicle's HEARTBEAT shows a new mode; a ``statustext`` per STATUSTEXT."""
        hb = tel.heartbeat
        if hb is not None and hb.mode_name != self._mode:
            state = "armed" if hb.armed else "disarmed"
            self.log.event(
                t, "mode", f"vehicle mode {hb.mode_name}, {state}", mode=hb.mode_name, armed=hb.armed
            )
            self._mode = hb.mode_name
        while tel.texts:
            self.log.event(t, "statustext", tel.texts.popleft())

    def pilot(self, t: float, step: PilotStep, pilot: LandingPilot) -> None:
        """A ``commit`` event when the step committed the landing, ``go-around`` when the pilot went back to
        the approach."""
        if step.committed:
            ttc = pilot.time_to_commit
            msg = f"landing committed (N* = {step.record.N}) {ttc:.2f} s after the engage"
            self.log.event(t, "commit", msg, N=step.record.N, time_to_commit=ttc)
        elif self._pilot_phase is PilotPhase.LANDING and step.phase is PilotPhase.APPROACH:
            msg = "no feasible horizon: the pilot goes around"
            self.log.event(t, "go-around", msg, go_arounds=pilot.go_arounds)
        self._pilot_phase = step.phase

    @staticmethod
    def link(t: float, tel: Any, deck_time: float | None) -> dict[str, Any]:
        """The ``link`` field of a step: input ages [s] and the vehicle's mode, arming and landed state."""
        hb = tel.heartbeat

        def age(x: float | None) -> float | None:
            return None if x is None else t - x

        return {
            "state_age": age(tel.state_time),
            "deck_age": age(deck_time),
            "heartbeat_age": age(tel.heartbeat_time),
            "mode": None if hb is None else hb.mode_name,
            "armed": None if hb is None else hb.armed,
            "landed_state": tel.landed_state,
        }
