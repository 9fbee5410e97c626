"""COMMAND_LONG requests that do not block the control loop: send, wait for the ACK, resend, give up.

PX4 answers a COMMAND_LONG with a COMMAND_ACK carrying the command id and a MAV_RESULT. A request is
resent (with ``confirmation`` incremented, as the protocol asks) when no ACK arrived within
``timeout``; IN_PROGRESS extends the wait; any other result ends it.
"""

from __future__ import annotations

import enum
import logging
from typing import Any

__all__ = [
    "MAV_CMD_COMPONENT_ARM_DISARM",
    "MAV_CMD_DO_SET_MODE",
    "MAV_RESULT_TEMPORARILY_REJECTED",
    "CommandRequest",
    "RequestStatus",
    "result_name",
]

logger = logging.getLogger(__name__)

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_IN_PROGRESS = 5
_RESULTS = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
}


def result_name(result: int) -> str:
    """MAV_RESULT name of ``result``."""
    return _RESULTS.get(int(result), f"MAV_RESULT {result}")


class RequestStatus(str, enum.Enum):
    PENDING = "pending"
    ACCEPTED = "accepted"
    FAILED = "failed"


class CommandRequest:
    """One COMMAND_LONG in flight.

    Parameters
    ----------
    link : MavlinkLink
    acks : dict
        The telemetry's ``command id -> last MAV_RESULT`` map (the request clears its entry first).
    target : (int, int)
        System and component of the vehicle.
    command : int
        MAV_CMD id.
    params : sequence of float
        param1..param7 (missing ones are 0).
    now : float  [s]
        Send time on the bridge's clock.
    timeout : float  [s]
        Wait before a resend.
    retries : int
        Resends before the request fails.
    name : str
        For messages ("OFFBOARD", "arm", ...).
    """

    def __init__(
        self,
        link: Any,
        acks: dict[int, int],
        target: tuple[int, int],
        command: int,
        params: tuple[float, ...],
        now: float,
        timeout: float,
        retries: int,
        name: str,
    ) -> None:
        self.link, self.acks, self.target, self.command = link, acks, target, int(command)
        self.params = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        self.timeout, self.retries, self.name = float(timeout), int(retries), name
        self.status = RequestStatus.PENDING
        self.result: int | None = None
        self.attempts = 0
        self.acks.pop(self.command, None)
        self._send(now)

    def _send(self, now: float) -> None:
        self.link.mav.command_long_send(
            self.target[0], self.target[1], self.command, self.attempts, *self.params
        )
        self.attempts += 1
        self._sent_at = now
        logger.debug("COMMAND_LONG %s (%d) attempt %d", self.name, self.command, self.attempts)

    def poll(self, now: float) -> RequestStatus:
        """Check for the ACK; resend on timeout; returns the status."""
        if self.status is not RequestStatus.PENDING:
            return self.status
        result = self.acks.pop(self.command, None)
        if result is not None:
            self.result = result
            if result == MAV_RESULT_IN_PROGRESS:
                self._sent_at = now
            else:
                self.status = (
                    RequestStatus.ACCEPTED if result == MAV_RESULT_ACCEPTED else RequestStatus.FAILED
                )
                return self.status
        if now - self._sent_at >= self.timeout:
            if self.attempts > self.retries:
                self.status = RequestStatus.FAILED
            else:
                self._send(now)
        return self.status

    def describe(self) -> str:
        """E.g. ``"OFFBOARD: TEMPORARILY_REJECTED after 1 attempt(s)"``."""
        res = "no COMMAND_ACK" if self.result is None else result_name(self.result)
        return f"{self.name}: {res} after {self.attempts} attempt(s)"
