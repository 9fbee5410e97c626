"""Settings of the bridge, its safety supervisor and the loopback stand-in: frozen, validated, from TOML.

Three tables may be added to a project config file (``rvhmpc fly --config F``): ``[bridge]``,
``[supervisor]`` and ``[standin]``. Every field has a default, documented where it is declared with the
reason for its value; an error names the dotted field (``supervisor.state_max_age``) and the fix.
:func:`load_fly_config` reads such a file: the three tables here, the rest with
:func:`rvhmpc.config.parse_config`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, get_args, get_type_hints

from rvhmpc.bridge.px4 import COM_DISARM_LAND_DEFAULT, COM_OF_LOSS_T_DEFAULT, MPC_LAND_SPEED_DEFAULT
from rvhmpc.config import Config, parse_config
from rvhmpc.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "ABORT_MODES",
    "BridgeSettings",
    "FlyConfig",
    "StandInSettings",
    "SupervisorSettings",
    "load_fly_config",
]

ABORT_MODES = ("hold", "land")


def _positive(obj: Any, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ConfigError(f"{name}: must be a positive finite number, got {v!r}")


@dataclass(frozen=True)
class BridgeSettings:
    """``[bridge]``: the MAVLink link to PX4 and the flight sequence of ``rvhmpc fly``."""

    hover_thrust: float | None = dataclasses.field(default=None, metadata={"none": "auto"})
    """Normalised thrust [0-1] that holds the vehicle at hover (PX4's MPC_THR_HOVER or its hover-thrust
    estimate). ``"auto"`` (None) assumes a linear thrust curve up to ``vehicle.max_thrust``:
    m g / max_thrust = 0.592 for the X500 model, which is what the loopback stand-in implements. Thrust
    T [N] is sent as ``hover_thrust * T / (m g)``, clipped to [0, 1]."""
    observe_time: float = 20.0
    """[s] Deck observation by the EKF before the bridge takes control: the same 20 s as ``rvhmpc land``
    (the Table III deck's slowest component has a 63 s period; 20 s lets the frequency bank settle)."""
    stream_lead_time: float = 0.5
    """[s] Setpoints streamed before OFFBOARD is requested. PX4 refuses OFFBOARD unless a setpoint arrived
    within COM_OF_LOSS_T (1 s); 0.5 s is 10 setpoints at 20 Hz."""
    heartbeat_timeout: float = 10.0
    """[s] Wait for the vehicle's first HEARTBEAT (PX4 sends one per second) before giving up."""
    command_timeout: float = 0.5
    """[s] Wait for a COMMAND_ACK before resending a COMMAND_LONG (PX4 answers within milliseconds)."""
    command_retries: int = 4
    """Resends of an unanswered COMMAND_LONG (mode change, arming) before the request fails."""
    abort_timeout: float = 5.0
    """[s] After an abort, how long the bridge keeps commanding the abort mode until the vehicle's
    HEARTBEAT confirms it; past that it relies on PX4's own offboard-loss failsafe (COM_OF_LOSS_T)."""
    touchdown_idle_time: float = 0.5
    """[s] Zero-thrust setpoints after touchdown, before the disarm request."""
    disarm_after_touchdown: bool = True
    """Request a disarm once the vehicle reports it has landed (PX4 accepts it only when landed)."""
    rate_limits: tuple[float, float, float] | None = dataclasses.field(
        default=None, metadata={"none": "auto"}
    )
    """[rad/s] Saturation of the body-rate setpoint (roll, pitch, yaw). ``"auto"`` (None) uses the vehicle
    model's limits, PX4's defaults MC_ROLLRATE_MAX = MC_PITCHRATE_MAX = 220 deg/s, MC_YAWRATE_MAX = 200
    deg/s: PX4 clamps to these anyway, and ``rvhmpc land``'s simulated vehicle clips the same way."""
    deadline: float | None = dataclasses.field(default=None, metadata={"none": "period"})
    """[s] Wall time a control step may take from its scheduled start; a later step is a deadline miss.
    ``"period"`` (None) = the control period ``mpc.dt``."""
    lockstep_timeout: float = 10.0
    """[s, wall] In lockstep, wait for the vehicle's next tick this long before declaring the link lost."""
    source_system: int = 1
    """MAVLink system id of the bridge: a companion computer shares its vehicle's id."""
    source_component: int = 191
    """MAVLink component id of the bridge: MAV_COMP_ID_ONBOARD_COMPUTER."""
    allow_remote: bool = False
    """Allow listening sockets (``udpin:``, ``tcpin:``, the JSON deck stream) on non-loopback addresses.
    Off: anything on the network could otherwise inject a deck pose or vehicle state."""

    def __post_init__(self) -> None:
        _positive(
            self,
            "observe_time",
            "stream_lead_time",
            "heartbeat_timeout",
            "command_timeout",
            "abort_timeout",
            "lockstep_timeout",
        )
        if self.hover_thrust is not None and not (0.0 < self.hover_thrust < 1.0):
            raise ConfigError(f"hover_thrust: must be in (0, 1) or 'auto', got {self.hover_thrust!r}")
        if not (0 <= self.touchdown_idle_time <= 10):
            raise ConfigError(f"touchdown_idle_time: must be in [0, 10] s, got {self.touchdown_idle_time!r}")
        if not (isinstance(self.command_retries, int) and 0 <= self.command_retries <= 20):
            raise ConfigError(f"command_retries: must be an integer in [0, 20], got {self.command_retries!r}")
        rl = self.rate_limits
        if rl is not None and (len(rl) != 3 or not all(math.isfinite(r) and r > 0 for r in rl)):
            raise ConfigError(
                f"rate_limits: need three positive finite rates [rad/s] or 'auto', got {self.rate_limits!r}"
            )
        if self.deadline is not None and not (math.isfinite(self.deadline) and self.deadline > 0):
            raise ConfigError(
                f"deadline: must be a positive number of seconds or 'period', got {self.deadline!r}"
            )
        for name in ("source_system", "source_component"):
            v = getattr(self, name)
            if not (isinstance(v, int) and 1 <= v <= 255):
                raise ConfigError(f"{name}: must be a MAVLink id in [1, 255], got {v!r}")


@dataclass(frozen=True)
class SupervisorSettings:
    """``[supervisor]``: the limits of the safety supervisor (independent of the MPC)."""

    state_max_age: float = 0.2
    """[s] Oldest acceptable vehicle state: 4 control periods (PX4 streams ODOMETRY at >= 30 Hz)."""
    deck_max_age: float = 0.25
    """[s] Oldest acceptable deck pose: 5 control periods (motion capture runs at >= 50 Hz); the EKF
    bridges short gaps, a longer one means its prediction is no longer fed."""
    link_timeout: float = 2.5
    """[s] No HEARTBEAT from the vehicle for this long = link lost (PX4 sends one per second: two missed
    beats and a half)."""
    geofence_min: tuple[float, float, float] = (-6.0, -6.0, -0.5)
    """[m] Lower corner of the allowed box, world frame (ENU: x east, y north, z up), origin at the
    deck's mean position in the paper's set-up: a 12 m x 12 m lab floor. Set it to your flight area."""
    geofence_max: tuple[float, float, float] = (6.0, 6.0, 6.0)
    """[m] Upper corner of the allowed box (z up to 6 m: Table III starts 2.5 m above the deck)."""
    max_tilt_deg: float = 50.0
    """[deg] Largest tilt of the thrust axis from vertical: the controller's bound is 40 deg
    (``axes.x.x_max[2]`` = 0.7 rad); 10 deg beyond it the vehicle is not following the plan."""
    max_body_rate: float = 5.0
    """[rad/s] Largest measured |p|, |q| or |r|: PX4 caps commanded rates at 3.8 rad/s (220 deg/s);
    5 rad/s leaves 30 % for overshoot."""
    max_infeasible_steps: int = 3
    """M: more than M consecutive steps with no feasible horizon (safe input) aborts (0.15 s at 20 Hz)."""
    abort_mode: str = "hold"
    """PX4 mode commanded on abort: "hold" (AUTO_LOITER, stays in the air for the pilot) or "land"."""

    def __post_init__(self) -> None:
        _positive(self, "state_max_age", "deck_max_age", "link_timeout", "max_tilt_deg", "max_body_rate")
        if self.max_tilt_deg >= 90:
            raise ConfigError(f"max_tilt_deg: must be below 90 deg, got {self.max_tilt_deg!r}")
        lo, hi = tuple(map(float, self.geofence_min)), tuple(map(float, self.geofence_max))
        if len(lo) != 3 or len(hi) != 3 or not all(math.isfinite(v) for v in lo + hi):
            raise ConfigError("geofence_min/geofence_max: need three finite coordinates [m] each")
        if not all(a < b for a, b in zip(lo, hi)):
            raise ConfigError(f"geofence_max: every coordinate must exceed geofence_min {lo}, got {hi}")
        if not (isinstance(self.max_infeasible_steps, int) and 0 <= self.max_infeasible_steps <= 100):
            raise ConfigError(
                f"max_infeasible_steps: must be an integer in [0, 100], got {self.max_infeasible_steps!r}"
            )
        if self.abort_mode not in ABORT_MODES:
            raise ConfigError(f"abort_mode: must be one of {ABORT_MODES}, got {self.abort_mode!r}")


@dataclass(frozen=True)
class StandInSettings:
    """``[standin]``: the loopback PX4 stand-in of ``rvhmpc vehicle`` (emulation: docs/px4-standin.md)."""

    com_of_loss_t: float = COM_OF_LOSS_T_DEFAULT
    """[s] PX4's COM_OF_LOSS_T (default 1.0 s): OFFBOARD needs a setpoint this recent, and falls back
    to Hold when the stream is silent this long (PX4 with COM_OBL_RC_ACT = 5, Hold)."""
    land_speed: float = MPC_LAND_SPEED_DEFAULT
    """[m/s] Descent speed of Land mode (PX4's MPC_LAND_SPEED, 0.7 m/s)."""
    auto_disarm_time: float = COM_DISARM_LAND_DEFAULT
    """[s] Disarm this long after touchdown (PX4's COM_DISARM_LAND, 2 s)."""
    state_rate: float = 50.0
    """[Hz] ODOMETRY rate in real time (PX4's onboard MAVLink mode streams it at 30-100 Hz)."""
    deck_rate: float = 50.0
    """[Hz] Deck pose rate in real time (a motion-capture stream)."""
    physics_dt: float = 0.01
    """[s] Physics and touchdown-check step, 10 ms as in ``rvhmpc land`` (RotorPy sub-steps within)."""
    deck_position_noise: float = 0.01
    """[m] Std of the deck position noise, 1 cm as ``rvhmpc land``'s deck measurement."""
    deck_angle_noise: float = 0.01
    """[rad] Std of the deck attitude noise (per Euler angle), as ``rvhmpc land``."""
    start_armed: bool = False
    """Start armed in Hold at the start point (a pilot flew there) instead of disarmed and held there."""
    lockstep_timeout: float = 2.0
    """[s, wall] In lockstep, wait for the bridge's reply this long; then run on without waiting."""
    connect_timeout: float = 60.0
    """[s, wall] Wait this long for the first message of a bridge."""
    duration: float = 120.0
    """[s, simulated] Stop after this much simulated time."""
    linger_after_disarm: float = 1.0
    """[s, simulated] Keep publishing this long after the post-touchdown disarm, then stop."""
    deck_system: int = 2
    """MAVLink system id of the simulated motion-capture system that publishes the deck pose."""
    deck_time_offset: float | None = dataclasses.field(default=None, metadata={"none": "auto"})
    """[s] Deck-motion time at simulated time 0. ``"auto"`` (None): the deck reaches its ``rvhmpc land``
    phase when the bridge starts landing, at bridge.observe_time + bridge.stream_lead_time + two ACK
    periods + scenario.hover_time = 25.6 s by default, so the loopback flight replays ``rvhmpc land``'s
    scenario (the landing is sensitive to the deck's phase: docs/px4-standin.md)."""

    def __post_init__(self) -> None:
        _positive(
            self,
            "com_of_loss_t",
            "land_speed",
            "state_rate",
            "deck_rate",
            "physics_dt",
            "lockstep_timeout",
            "connect_timeout",
            "duration",
        )
        if self.deck_time_offset is not None and not math.isfinite(self.deck_time_offset):
            raise ConfigError(f"deck_time_offset: must be seconds or 'auto', got {self.deck_time_offset!r}")
        for name in ("auto_disarm_time", "deck_position_noise", "deck_angle_noise", "linger_after_disarm"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"{name}: must be a finite number >= 0, got {v!r}")
        if self.physics_dt > 0.05:
            raise ConfigError(
                f"physics_dt: must be at most 0.05 s (one control period), got {self.physics_dt!r}"
            )
        if not (isinstance(self.deck_system, int) and 2 <= self.deck_system <= 255):
            raise ConfigError(
                f"deck_system: must be a MAVLink id in [2, 255] (1 is the vehicle), got {self.deck_system!r}"
            )


@dataclass(frozen=True)
class FlyConfig:
    """A project config with the three tables of this module."""

    config: Config
    bridge: BridgeSettings = dataclasses.field(default_factory=BridgeSettings)
    supervisor: SupervisorSettings = dataclasses.field(default_factory=SupervisorSettings)
    standin: StandInSettings = dataclasses.field(default_factory=StandInSettings)

    @property
    def deck_time_offset(self) -> float:
        """[s] ``standin.deck_time_offset`` with "auto" resolved (see :class:`StandInSettings`)."""
        if self.standin.deck_time_offset is not None:
            return self.standin.deck_time_offset
        b, c = self.bridge, self.config
        return -(b.observe_time + b.stream_lead_time + 2 * c.mpc.dt + c.scenario.hover_time)


_TABLES = {"bridge": BridgeSettings, "supervisor": SupervisorSettings, "standin": StandInSettings}


def _coerce(value: Any, typ: Any, where: str, none: str | None) -> Any:
    args = get_args(typ)
    if type(None) in args:
        if isinstance(value, str) and value.strip().lower() == none:
            return None
        typ = next(a for a in args if a is not type(None))
        args = get_args(typ)
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            hint = f" or {none!r}" if none else ""
            raise ConfigError(f"{where}: expected a number{hint}, got {value!r}")
        return float(value)
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if not isinstance(value, (list, tuple)) or len(value) != len(args):
        raise ConfigError(f"{where}: expected a list of {len(args)} numbers, got {value!r}")
    return tuple(_coerce(v, float, f"{where}[{i}]", None) for i, v in enumerate(value))


def _build(cls: type, table: Any, where: str) -> Any:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table")
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown}; known: {sorted(names)}")
    hints = get_type_hints(cls)
    kwargs = {
        f.name: _coerce(table[f.name], hints[f.name], f"{where}.{f.name}", f.metadata.get("none"))
        for f in fields(cls)
        if f.name in table
    }
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None


def load_fly_config(path: str | Path | None = None) -> FlyConfig:
    """Read a TOML config with optional ``[bridge]``, ``[supervisor]`` and ``[standin]`` tables.

    Parameters
    ----------
    path : str or Path, optional
        A full project config (as for ``rvhmpc land --config``); None loads the packaged default and
        the defaults of this module.

    Raises
    ------
    ConfigError
        Naming the dotted field that is wrong.
    """
    if path is None:
        text, where = resources.files("rvhmpc").joinpath("data/default.toml").read_text(), "default config"
    else:
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"--config: file {str(p)!r} does not exist")
        text, where = p.read_text(), str(p)
    try:
        data = dict(tomllib.loads(text))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML: {exc}") from None
    tables = {name: _build(cls, data.pop(name), name) for name, cls in _TABLES.items() if name in data}
    return FlyConfig(config=parse_config(data), **tables)
