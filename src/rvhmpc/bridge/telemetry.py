"""What the bridge knows about the vehicle, decoded from its MAVLink messages into the project's frames.

:class:`Telemetry` consumes every message of the vehicle link. From the autopilot (the system and
component of its HEARTBEAT):

* HEARTBEAT -> mode (:class:`~rvhmpc.bridge.px4.Px4Mode`), armed flag, autopilot type;
* ODOMETRY (``frame_id`` LOCAL_NED; velocity in ``child_frame_id`` BODY_FRD as PX4 sends it, or
  LOCAL_NED) -> :class:`VehicleState`; LOCAL_POSITION_NED + ATTITUDE_QUATERNION are used instead while
  no ODOMETRY arrives;
* EXTENDED_SYS_STATE -> landed state; COMMAND_ACK -> per-command results; STATUSTEXT -> texts;
* PARAM_VALUE -> :attr:`Telemetry.params` (:mod:`~rvhmpc.bridge.params`);
* SYSTEM_TIME -> the lockstep clock tick (only in lockstep).

From the deck system (``deck_system``): ATT_POS_MOCAP, or LANDING_TARGET with ``position_valid`` in
LOCAL_NED -> :class:`DeckMeasurement`. A non-finite value is never turned into a state: it is recorded
in :attr:`Telemetry.non_finite` for the supervisor. Each received input is stamped by ``stamp``
(the bridge's clock; in lockstep the message's own time).
"""

from __future__ import annotations

import logging
import struct
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from rvhmpc.bridge import frames
from rvhmpc.bridge.px4 import Px4Mode, decode_custom_mode, mode_name
from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = ["Heartbeat", "Telemetry", "param_from_wire", "param_name", "param_to_wire"]

logger = logging.getLogger(__name__)

#: MAVLink numbers used here (checked against pymavlink in the tests).
MAV_AUTOPILOT_PX4 = 12
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_FRD = 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_LANDED_STATE_ON_GROUND = 1
MAV_LANDED_STATE_IN_AIR = 2
MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32 = 6, 9
MULTICOPTER_TYPES = {2, 3, 4, 13, 14, 15}  # quad, coaxial, heli, hexa, octo, tri
#: LOCAL_POSITION_NED and ATTITUDE_QUATERNION closer than this are combined into one state [s].
ATTITUDE_MATCH = 0.05


@dataclass(frozen=True)
class Heartbeat:
    """The vehicle's latest HEARTBEAT, decoded."""

    system: int
    component: int
    autopilot: int
    vehicle_type: int
    armed: bool
    custom_mode: int
    system_status: int

    @property
    def mode(self) -> Px4Mode | None:
        return decode_custom_mode(self.custom_mode)

    @property
    def mode_name(self) -> str:
        return mode_name(self.custom_mode)

    @property
    def is_px4(self) -> bool:
        return self.autopilot == MAV_AUTOPILOT_PX4

    def describe(self) -> str:
        kind = "multicopter" if self.vehicle_type in MULTICOPTER_TYPES else f"MAV_TYPE {self.vehicle_type}"
        return (
            f"system {self.system}/{self.component}, autopilot {self.autopilot}"
            f"{' (PX4)' if self.is_px4 else ''}, {kind}, {'armed' if self.armed else 'disarmed'}, "
            f"mode {self.mode_name}"
        )


def _finite(*values: Any) -> bool:
    return all(bool(np.all(np.isfinite(np.asarray(v, dtype=float)))) for v in values)


class Telemetry:
    """The bridge's view of the vehicle and (optionally) of a deck system on the same link.

    Parameters
    ----------
    stamp : callable
        ``stamp(message_time_or_None) -> float``: the time [s] a received input is stamped with.
    deck_system : int or None
        System id whose ATT_POS_MOCAP / LANDING_TARGET are deck poses (None: deck from elsewhere).
    lockstep : bool
        Treat the vehicle's SYSTEM_TIME as the lockstep tick.
    """

    def __init__(
        self, stamp: Callable[[float | None], float], deck_system: int | None = None, lockstep: bool = False
    ) -> None:
        self.stamp = stamp
        self.deck_system = deck_system
        self.lockstep = lockstep
        self.target: tuple[int, int] | None = None
        self.heartbeat: Heartbeat | None = None
        self.heartbeat_time: float | None = None
        self.state: VehicleState | None = None
        self.state_time: float | None = None
        self.landed_state: int | None = None
        self.acks: dict[int, int] = {}
        self.texts: deque[str] = deque(maxlen=100)
        self.deck: deque[DeckMeasurement] = deque()
        self.non_finite: list[str] = []
        self.ticks: deque[float] = deque()
        self._odometry_seen = False
        self.params: dict[str, float] = {}
        """PARAM_VALUE answers: name -> value (integers decoded from PX4's byte-wise encoding)."""
        self.deck_autopilot: tuple[int, int] | None = None
        """(system, component) of an autopilot HEARTBEAT from the deck's system id (a wrong ``--deck``)."""
        self._attitude: tuple[float, Any] | None = None

    # ------------------------------------------------------------------ dispatch
    def handle(self, msg: Any) -> None:
        """Consume one message."""
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.deck_system is not None and src[0] == self.deck_system:
            if kind in ("ATT_POS_MOCAP", "LANDING_TARGET"):
                self._deck(kind, msg)
            elif kind == "HEARTBEAT" and msg.autopilot != 8 and self.deck_autopilot is None:
                self.deck_autopilot = src  # an autopilot on the deck's system id: --deck names the vehicle
            return
        if kind == "HEARTBEAT":
            self._heartbeat(msg, src)
            return
        if self.target is None or src != self.target:
            return
        handler = {
            "ODOMETRY": self._odometry,
            "LOCAL_POSITION_NED": self._local_position,
            "ATTITUDE_QUATERNION": self._attitude_quaternion,
            "EXTENDED_SYS_STATE": self._extended_sys_state,
            "COMMAND_ACK": self._ack,
            "STATUSTEXT": self._statustext,
            "SYSTEM_TIME": self._system_time,
            "PARAM_VALUE": self._param_value,
        }.get(kind)
        if handler is not None:
            handler(msg)

    def take_non_finite(self) -> tuple[str, ...]:
        """The non-finite inputs seen since the last call (and forget them)."""
        out, self.non_finite = tuple(self.non_finite), []
        return out

    # ------------------------------------------------------------------ vehicle
    def _heartbeat(self, msg: Any, src: tuple[int, int]) -> None:
        if msg.autopilot == 8:  # MAV_AUTOPILOT_INVALID: a GCS or companion, not a vehicle
            return
        if self.target is None:
            self.target = src
        if src != self.target:
            return
        self.heartbeat = Heartbeat(
            src[0],
            src[1],
            int(msg.autopilot),
            int(msg.type),
            bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
            int(msg.custom_mode),
            int(msg.system_status),
        )
        self.heartbeat_time = self.stamp(None)

    def _set_state(self, t_msg: float, p, v, q, w, what: str) -> None:
        if not _finite(p, v, q, w):
            self.non_finite.append(f"vehicle state ({what} has NaN/inf)")
            return
        t = self.stamp(t_msg)
        try:
            self.state = frames.vehicle_state_from_ned(t, p, v, q, w)
        except ValueError as exc:
            self.non_finite.append(f"vehicle state ({what}: {exc})")
            return
        self.state_time = t

    def _odometry(self, msg: Any) -> None:
        if msg.frame_id != MAV_FRAME_LOCAL_NED:
            self.non_finite.append(f"vehicle state (ODOMETRY frame_id {msg.frame_id} is not LOCAL_NED)")
            return
        if msg.child_frame_id not in (MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_NED):
            self.non_finite.append(
                f"vehicle state (ODOMETRY child_frame_id {msg.child_frame_id} unsupported)"
            )
            return
        self._odometry_seen = True
        q = np.asarray(msg.q, dtype=float)
        v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        if msg.child_frame_id == MAV_FRAME_BODY_FRD and _finite(q, v) and np.linalg.norm(q) > 1e-9:
            v = _rotation_wxyz(q) @ v  # PX4 sends the velocity in the body frame: FRD -> NED
        self._set_state(
            msg.time_usec * 1e-6,
            [msg.x, msg.y, msg.z],
            v,
            q,
            [msg.rollspeed, msg.pitchspeed, msg.yawspeed],
            "ODOMETRY",
        )

    def _attitude_quaternion(self, msg: Any) -> None:
        self._attitude = (msg.time_boot_ms * 1e-3, msg)

    def _local_position(self, msg: Any) -> None:
        if self._odometry_seen or self._attitude is None:
            return
        t_att, att = self._attitude
        t = msg.time_boot_ms * 1e-3
        if abs(t - t_att) > ATTITUDE_MATCH:
            return
        self._set_state(
            t,
            [msg.x, msg.y, msg.z],
            [msg.vx, msg.vy, msg.vz],
            [att.q1, att.q2, att.q3, att.q4],
            [att.rollspeed, att.pitchspeed, att.yawspeed],
            "LOCAL_POSITION_NED",
        )

    def _extended_sys_state(self, msg: Any) -> None:
        self.landed_state = int(msg.landed_state)

    def _ack(self, msg: Any) -> None:
        self.acks[int(msg.command)] = int(msg.result)

    def _statustext(self, msg: Any) -> None:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        self.texts.append(text.rstrip("\x00"))

    def _param_value(self, msg: Any) -> None:
        name = (
            msg.param_id if isinstance(msg.param_id, str) else bytes(msg.param_id).decode("ascii", "replace")
        )
        self.params[name.rstrip("\x00")] = param_from_wire(msg.param_value, msg.param_type)

    def _system_time(self, msg: Any) -> None:
        if self.lockstep:
            self.ticks.append(msg.time_boot_ms * 1e-3)

    # ------------------------------------------------------------------ deck
    def _deck(self, kind: str, msg: Any) -> None:
        if kind == "LANDING_TARGET" and (
            not getattr(msg, "position_valid", 0) or msg.frame != MAV_FRAME_LOCAL_NED
        ):
            return
        p = np.array([msg.x, msg.y, msg.z], dtype=float)
        q = np.asarray(msg.q, dtype=float)
        t = self.stamp(msg.time_usec * 1e-6)
        if not (_finite(p, q) and np.linalg.norm(q) > 1e-9):
            self.non_finite.append(f"deck pose ({kind} has NaN/inf or a zero quaternion)")
            self.deck.append(DeckMeasurement(t, np.full(3, np.nan), np.full(3, np.nan)))
            return
        self.deck.append(
            frames.deck_measurement(t, frames.world_from_ned(p), frames.attitude_from_mavlink(q))
        )


def param_name(msg: Any) -> str:
    """The parameter name of a PARAM_VALUE or PARAM_REQUEST_READ (16 chars, NUL-padded on the wire)."""
    name = msg.param_id
    if not isinstance(name, str):
        name = bytes(name).decode("ascii", "replace")
    return name.rstrip("\x00")


def param_to_wire(value: float, param_type: int) -> float:
    """PARAM_VALUE.param_value of ``value``: PX4 sends integers byte-wise (the int's bytes as a float)."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<f", struct.pack("<i", int(round(value))))[0]
    return float(value)


def param_from_wire(raw: float, param_type: int) -> float:
    """Inverse of :func:`param_to_wire`."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return float(struct.unpack("<i", struct.pack("<f", float(raw)))[0])
    return float(raw)


def _rotation_wxyz(q: Any) -> np.ndarray:
    return Rotation.from_quat(frames.quat_wxyz_to_xyzw(np.asarray(q, float) / np.linalg.norm(q))).as_matrix()
