"""Taking control of the vehicle: the setpoint stream's lead, the OFFBOARD request with its retries, arming.

PX4 enters OFFBOARD only while it receives a setpoint stream, so the bridge streams first and requests
the mode once the setpoints *actually sent* span ``bridge.stream_lead_time`` (the request follows that
step's setpoint, it does not replace it). MAVLink's TEMPORARILY_REJECTED means "try again": the request
is repeated every ``bridge.command_timeout`` while the first request is less than
``bridge.offboard_retry_s`` old; any other refusal, or the window running out, fails the take-over.
Then, if the vehicle is disarmed, the arming request (:class:`~rvhmpc.bridge.commands.CommandRequest`).
"""

from __future__ import annotations

import enum
import logging
from typing import Any

from rvhmpc.bridge.abort import mode_request
from rvhmpc.bridge.commands import (
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_RESULT_TEMPORARILY_REJECTED,
    CommandRequest,
    RequestStatus,
)
from rvhmpc.bridge.px4 import Px4Mode
from rvhmpc.config import BridgeConfig

__all__ = ["Takeover", "TakeoverStatus", "arm_request"]

logger = logging.getLogger(__name__)

#: Sent setpoints spanning this much less than the lead still meet it [s] (clock rounding).
LEAD_TOL = 1e-9


class TakeoverStatus(str, enum.Enum):
    STREAMING = "streaming"
    """The lead is not met yet: no request sent."""
    OFFBOARD = "offboard"
    """OFFBOARD requested (or waiting to retry)."""
    ARMING = "arming"
    DONE = "done"
    """OFFBOARD and armed: the vehicle is the bridge's."""
    FAILED = "failed"


def arm_request(link: Any, telemetry: Any, t: float, settings: BridgeConfig, arm: bool) -> CommandRequest:
    """MAV_CMD_COMPONENT_ARM_DISARM (arm or disarm) sent at ``t`` [s]."""
    return CommandRequest(
        link,
        telemetry.acks,
        telemetry.target,
        MAV_CMD_COMPONENT_ARM_DISARM,
        (1.0 if arm else 0.0,),
        t,
        settings.command_timeout,
        settings.command_retries,
        "arm" if arm else "disarm",
    )


class Takeover:
    """The take-over sequence of the module docstring.

    Parameters
    ----------
    link : MavlinkLink
    telemetry : Telemetry
    settings : BridgeConfig
    """

    def __init__(self, link: Any, telemetry: Any, settings: BridgeConfig) -> None:
        self.link, self.tel, self.bs = link, telemetry, settings
        self.status = TakeoverStatus.STREAMING
        self.request: CommandRequest | None = None
        self.sent: list[float] = []
        """Times [s] of the setpoints sent before the first OFFBOARD request."""
        self.offboard_attempts = 0
        self.failure = ""
        self._t_first: float | None = None
        self._retry_at: float | None = None
        self._last_request_t = 0.0

    @property
    def requested(self) -> bool:
        """The bridge asked for control (an OFFBOARD request went out)."""
        return self._t_first is not None

    def setpoint_sent(self, t: float) -> None:
        """A setpoint went on the wire at ``t`` [s]; requests OFFBOARD once the sent ones span the lead."""
        if self.status is not TakeoverStatus.STREAMING:
            return
        self.sent.append(t)
        if t - self.sent[0] >= self.bs.stream_lead_time - LEAD_TOL:
            self._t_first = t
            self._request_offboard(t)
            self.status = TakeoverStatus.OFFBOARD

    def _request_offboard(self, t: float) -> None:
        self.offboard_attempts += 1
        self.request = mode_request(self.link, self.tel, Px4Mode.OFFBOARD, t, self.bs)
        self._retry_at, self._last_request_t = None, t
        logger.info("OFFBOARD requested (request %d) at t=%.2f s", self.offboard_attempts, t)

    def poll(self, t: float) -> TakeoverStatus:
        """Advance at ``t`` [s]; returns the status (``failure`` says why on FAILED)."""
        if self.status is TakeoverStatus.OFFBOARD:
            self._poll_offboard(t)
        elif self.status is TakeoverStatus.ARMING:
            st = self.request.poll(t)
            if st is RequestStatus.ACCEPTED:
                self.status = TakeoverStatus.DONE
            elif st is RequestStatus.FAILED:
                self._fail("arming refused: " + self.request.describe())
        return self.status

    def _poll_offboard(self, t: float) -> None:
        if self._retry_at is not None:
            if t >= self._retry_at - LEAD_TOL:
                self._request_offboard(t)
            return
        st = self.request.poll(t)
        if st is RequestStatus.ACCEPTED:
            hb = self.tel.heartbeat
            if hb is not None and hb.armed:
                self.status = TakeoverStatus.DONE
            else:
                self.request = arm_request(self.link, self.tel, t, self.bs, True)
                self.status = TakeoverStatus.ARMING
        elif st is RequestStatus.FAILED:
            retry_at = max(t, self._last_request_t + self.bs.command_timeout)  # every command_timeout
            if (
                self.request.result == MAV_RESULT_TEMPORARILY_REJECTED
                and retry_at - self._t_first <= self.bs.offboard_retry_s + LEAD_TOL
            ):
                self._retry_at = retry_at
                logger.info("OFFBOARD temporarily rejected at t=%.2f s: retrying at %.2f s", t, retry_at)
                return
            retried = self.bs.offboard_retry_s
            window = (
                f" (TEMPORARILY_REJECTED retried for bridge.offboard_retry_s = {retried:g} s)"
                if self.request.result == MAV_RESULT_TEMPORARILY_REJECTED
                else ""
            )
            self._fail(
                f"OFFBOARD refused: {self.request.describe()}, {self.offboard_attempts} request(s){window}"
            )

    def _fail(self, why: str) -> None:
        self.failure = why
        self.status = TakeoverStatus.FAILED
