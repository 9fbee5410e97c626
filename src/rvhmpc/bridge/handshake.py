"""Finding the vehicle: exchange HEARTBEATs, check it is a PX4 multicopter that may be flown."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rvhmpc.bridge.outcome import BridgeInputError
from rvhmpc.bridge.telemetry import Heartbeat, Telemetry
from rvhmpc.errors import ConfigError

__all__ = ["connect_vehicle", "deck_is_vehicle_error", "send_heartbeat"]


def deck_is_vehicle_error(system: int, why: str) -> ConfigError:
    """The named error for a ``--deck mavlink:N`` whose N is the vehicle's own system id."""
    return ConfigError(
        f"--deck mavlink:{system}: system {system} is the vehicle ({why}); the deck's motion-capture "
        f"system needs its own MAVLink system id: --deck mavlink:2 (or the id your mocap bridge sends as)"
    )


def send_heartbeat(link: Any) -> None:
    """The bridge's own HEARTBEAT: an onboard controller, not an autopilot (MAV_AUTOPILOT_INVALID)."""
    m = link.mavlink
    link.mav.heartbeat_send(m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)


def connect_vehicle(
    link: Any, telemetry: Telemetry, pump: Callable[[float], None], timeout: float, arm: bool
) -> Heartbeat:
    """Send HEARTBEATs until the vehicle's arrives (a ``udpin`` vehicle learns our address from them).

    Parameters
    ----------
    link : MavlinkLink
    telemetry : Telemetry
        Fed by ``pump``.
    pump : callable
        ``pump(timeout)`` receives for up to ``timeout`` [s].
    timeout : float  [s, wall]
    arm : bool
        The bridge may arm the vehicle (``--arm``).

    Raises
    ------
    BridgeInputError
        No HEARTBEAT within ``timeout``; not PX4; disarmed without ``--arm``.
    """
    t_end = time.perf_counter() + timeout
    while telemetry.heartbeat is None:
        if telemetry.deck_autopilot is not None:
            raise deck_is_vehicle_error(telemetry.deck_autopilot[0], "its HEARTBEAT is an autopilot's")
        if time.perf_counter() > t_end:
            signed = getattr(link, "rejected", 0)
            hint = (
                f" ({signed} packet(s) dropped for a missing or wrong signature: check bridge.signing_key "
                "against the vehicle's key)"
                if signed
                else ""
            )
            raise BridgeInputError(
                f"--connect: no HEARTBEAT from a vehicle on {link.url} within {timeout:g} s; check the "
                f"URL, the cable or PX4's MAVLink instance{hint}"
            )
        send_heartbeat(link)
        pump(0.2)
    hb = telemetry.heartbeat
    if not hb.is_px4:
        raise BridgeInputError(
            f"--connect: the vehicle on {link.url} is not PX4 (HEARTBEAT autopilot {hb.autopilot}, PX4 is "
            "12); rvhmpc fly speaks PX4's offboard protocol only"
        )
    if not hb.armed and not arm:
        raise BridgeInputError(
            "--arm: the vehicle is disarmed; pass --arm to let rvhmpc fly arm it in OFFBOARD, or arm it and "
            "fly it to the start point first"
        )
    return hb
