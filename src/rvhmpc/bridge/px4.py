"""The parts of PX4's MAVLink dialect the bridge and the stand-in share: custom modes and a few numbers.

PX4 reports its flight mode in HEARTBEAT.custom_mode as a ``px4_custom_mode`` union
(``src/modules/commander/px4_custom_mode.h``): bits 16-23 hold the *main* mode, bits 24-31 the *sub*
mode (only AUTO and POSCTL use sub modes). The same pair is what MAV_CMD_DO_SET_MODE takes, in param2
(main) and param3 (sub), with param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.

The defaults below are PX4's (v1.14 - v1.16 parameter files); they are what the loopback stand-in
emulates and what ``docs/flying.md`` asks a user to check on a real vehicle.
"""

from __future__ import annotations

import enum

__all__ = [
    "ARM_FORCE_MAGIC",
    "COM_DISARM_LAND_DEFAULT",
    "COM_OF_LOSS_T_DEFAULT",
    "MPC_LAND_SPEED_DEFAULT",
    "ATTITUDE_AND_THRUST_TYPE_MASK",
    "RATES_AND_THRUST_TYPE_MASK",
    "Px4Mode",
    "TypeMask",
    "decode_custom_mode",
    "encode_custom_mode",
    "mode_name",
]

COM_OF_LOSS_T_DEFAULT = 1.0
"""[s] PX4's offboard-loss timeout COM_OF_LOSS_T: a setpoint stream silent this long loses OFFBOARD
(and OFFBOARD cannot be entered without a setpoint this recent)."""

MPC_LAND_SPEED_DEFAULT = 0.7
"""[m/s] PX4's Land-mode descent speed MPC_LAND_SPEED."""

COM_DISARM_LAND_DEFAULT = 2.0
"""[s] PX4's auto-disarm delay after a detected landing, COM_DISARM_LAND."""

ARM_FORCE_MAGIC = 21196
"""param2 of MAV_CMD_COMPONENT_ARM_DISARM that forces PX4 to (dis)arm regardless of its checks."""

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
"""param1 of MAV_CMD_DO_SET_MODE for a PX4 custom mode."""


class TypeMask(enum.IntFlag):
    """SET_ATTITUDE_TARGET.type_mask bits (MAVLink ATTITUDE_TARGET_TYPEMASK)."""

    BODY_ROLL_RATE_IGNORE = 1
    BODY_PITCH_RATE_IGNORE = 2
    BODY_YAW_RATE_IGNORE = 4
    THRUST_BODY_SET = 32
    THROTTLE_IGNORE = 64
    ATTITUDE_IGNORE = 128


RATES_AND_THRUST_TYPE_MASK = int(TypeMask.ATTITUDE_IGNORE)
"""Body rates and normalised thrust used, attitude ignored: PX4 then publishes a rates setpoint."""

ATTITUDE_AND_THRUST_TYPE_MASK = int(
    TypeMask.BODY_ROLL_RATE_IGNORE | TypeMask.BODY_PITCH_RATE_IGNORE | TypeMask.BODY_YAW_RATE_IGNORE
)
"""Attitude and normalised thrust used, body rates ignored: PX4 then publishes an attitude setpoint."""


class Px4Mode(enum.Enum):
    """PX4 flight modes as (main mode, sub mode) pairs of ``px4_custom_mode.h``."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    AUTO_READY = (4, 1)
    TAKEOFF = (4, 2)
    HOLD = (4, 3)
    """AUTO_LOITER, shown as "Hold" by QGroundControl."""
    MISSION = (4, 4)
    RTL = (4, 5)
    LAND = (4, 6)
    FOLLOW_TARGET = (4, 8)
    PRECLAND = (4, 9)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)

    @property
    def main(self) -> int:
        """Main mode (param2 of DO_SET_MODE)."""
        return self.value[0]

    @property
    def sub(self) -> int:
        """Sub mode (param3 of DO_SET_MODE)."""
        return self.value[1]


_BY_PAIR = {m.value: m for m in Px4Mode}


def encode_custom_mode(mode: Px4Mode) -> int:
    """HEARTBEAT.custom_mode of ``mode``: ``main << 16 | sub << 24``."""
    return (mode.main << 16) | (mode.sub << 24)


def decode_custom_mode(custom_mode: int) -> Px4Mode | None:
    """The :class:`Px4Mode` of a HEARTBEAT.custom_mode, or None for a pair this table does not know.

    POSCTL's sub modes (orbit, slow) decode as POSCTL.
    """
    main = (int(custom_mode) >> 16) & 0xFF
    sub = (int(custom_mode) >> 24) & 0xFF
    if main == Px4Mode.POSCTL.main:
        return Px4Mode.POSCTL
    return _BY_PAIR.get((main, sub))


def mode_name(custom_mode: int) -> str:
    """Readable name of a custom mode, ``"main 9 / sub 0"`` for unknown ones."""
    mode = decode_custom_mode(custom_mode)
    if mode is not None:
        return mode.name
    return f"main {(int(custom_mode) >> 16) & 0xFF} / sub {(int(custom_mode) >> 24) & 0xFF}"
