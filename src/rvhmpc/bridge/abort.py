"""The abort procedure: command a PX4 mode until the vehicle's HEARTBEAT shows it, for a bounded time.

After the supervisor aborts, the bridge sends no more setpoints and runs :class:`SafeModeRequest`:
MAV_CMD_DO_SET_MODE to Hold (or Land), resent every ``command_timeout`` until a HEARTBEAT received after
the abort shows the mode, for at most ``abort_timeout``. If the vehicle never confirms (the link is
down), PX4's own rule takes over: with no setpoint for COM_OF_LOSS_T it leaves OFFBOARD by itself.
"""

from __future__ import annotations

import math
from typing import Any

from rvhmpc.bridge.commands import MAV_CMD_DO_SET_MODE, CommandRequest, RequestStatus
from rvhmpc.bridge.px4 import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Px4Mode
from rvhmpc.config import BridgeConfig

__all__ = ["SafeModeRequest", "mode_request"]


def mode_request(
    link: Any, telemetry: Any, mode: Px4Mode, t: float, settings: BridgeConfig, retries: int | None = None
) -> CommandRequest:
    """MAV_CMD_DO_SET_MODE to the PX4 custom ``mode``, sent at ``t`` [s] (see :class:`CommandRequest`)."""
    return CommandRequest(
        link,
        telemetry.acks,
        telemetry.target,
        MAV_CMD_DO_SET_MODE,
        (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode.main, mode.sub),
        t,
        settings.command_timeout,
        settings.command_retries if retries is None else retries,
        mode.name,
    )


class SafeModeRequest:
    """Command ``mode`` from ``t0`` [s] until confirmed or ``settings.abort_timeout`` (module docstring).

    Attributes
    ----------
    confirmed : bool
        A HEARTBEAT received after ``t0`` showed ``mode``.
    message : str
        What happened, for the flight log.
    """

    def __init__(self, link: Any, telemetry: Any, mode: Px4Mode, t0: float, settings: BridgeConfig) -> None:
        self.telemetry, self.mode, self.t0, self.settings = telemetry, mode, float(t0), settings
        retries = max(1, math.ceil(settings.abort_timeout / settings.command_timeout))
        self.request = mode_request(link, telemetry, mode, t0, settings, retries)
        self.confirmed = False
        self.message = ""

    def step(self, t: float) -> bool:
        """Poll at ``t`` [s]; True once finished (confirmed, refused, or out of time)."""
        tel = self.telemetry
        hb = tel.heartbeat
        self.confirmed = hb is not None and hb.mode is self.mode and tel.heartbeat_time >= self.t0
        status = RequestStatus.ACCEPTED if self.confirmed else self.request.poll(t)
        if not (
            self.confirmed or status is RequestStatus.FAILED or t - self.t0 > self.settings.abort_timeout
        ):
            return False
        if self.confirmed:
            self.message = f"vehicle in {self.mode.name}"
        else:
            self.message = (
                f"{self.mode.name} not confirmed ({self.request.describe()}); PX4's offboard-loss "
                "failsafe (COM_OF_LOSS_T) applies"
            )
        return True
