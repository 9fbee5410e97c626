"""Configuration of a flight: the PX4 offboard bridge, its safety supervisor and the loopback stand-in.

``[bridge]`` is the MAVLink link to PX4 and the flight sequence of ``rvhmpc fly``; ``[supervisor]`` the
limits of the safety supervisor, independent of the MPC; ``[standin]`` the loopback PX4 stand-in of
``rvhmpc vehicle`` (what it emulates: docs/px4-standin.md). The values and their reasons are in
``rvhmpc/data/default.toml``; the PX4 parameters named here are PX4's (v1.14 - v1.16).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rvhmpc.errors import ConfigError

__all__ = [
    "ABORT_MODES",
    "ODOMETRY_VELOCITIES",
    "SETPOINT_MODES",
    "BridgeConfig",
    "StandInConfig",
    "SupervisorConfig",
]

ABORT_MODES = ("hold", "land")
SETPOINT_MODES = ("rates", "attitude")
ODOMETRY_VELOCITIES = ("ned", "body")


def _positive(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ConfigError(f"{name}: must be a positive finite number, got {v!r}")


def _non_negative(obj: object, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (math.isfinite(v) and v >= 0):
            raise ConfigError(f"{name}: must be a finite number >= 0, got {v!r}")


def _integer(obj: object, name: str, lo: int, hi: int, what: str = "an integer") -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ConfigError(f"{name}: must be {what} in [{lo}, {hi}], got {v!r}")


@dataclass(frozen=True)
class BridgeConfig:
    """``[bridge]``: the MAVLink link to PX4 and the flight sequence (:mod:`rvhmpc.bridge.fly`)."""

    hover_thrust: float | None = field(metadata={"none": "auto"})
    """Normalised thrust [0-1] that holds the vehicle at hover (PX4's MPC_THR_HOVER or its hover-thrust
    estimate); thrust T [N] is sent as ``hover_thrust T / (m g)``, clipped to [0, 1]. "auto": the
    vehicle's MPC_THR_HOVER when it reports one in (0, 1) (read before taking control), else a linear
    thrust curve up to ``vehicle.max_thrust``: m g / max_thrust (0.592 for the X500 model)."""
    observe_time: float
    """Deck observation by the EKF before the bridge takes control [s]: the bridge streams setpoints and
    requests OFFBOARD only after it, and the vehicle then holds ``mission.hover_time`` more before the
    landing is engaged. (A simulation's ``mission.observe_time`` counts to the engage instead; a flight
    observes before it commands anything, so the estimate has converged when it takes the vehicle.)"""
    stream_lead_time: float
    """Setpoints streamed before OFFBOARD is requested [s]: PX4 refuses OFFBOARD unless a setpoint
    arrived within COM_OF_LOSS_T."""
    heartbeat_timeout: float
    """Wait for the vehicle's first HEARTBEAT (and for its first state and deck pose) this long [s]."""
    command_timeout: float
    """Wait for a COMMAND_ACK this long before resending a COMMAND_LONG [s]."""
    command_retries: int
    """Resends of an unanswered COMMAND_LONG (mode change, arming) before the request fails."""
    abort_timeout: float
    """After an abort, command the abort mode until the vehicle's HEARTBEAT shows it, for at most this
    long [s]; past that PX4's own offboard-loss failsafe (COM_OF_LOSS_T) applies."""
    touchdown_idle_time: float
    """Zero-thrust setpoints after touchdown, before the disarm request [s]."""
    disarm_after_touchdown: bool
    """Request a disarm once the vehicle is down (PX4 accepts it only when landed)."""
    rate_limits: tuple[float, float, float] | None = field(metadata={"none": "auto"})
    """Saturation of the body-rate setpoint (roll, pitch, yaw) [rad/s]; "auto" = the vehicle's limits,
    ``vehicle.max_body_rates_deg`` (PX4's MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX)."""
    deadline: float | None = field(metadata={"none": "period"})
    """Wall time a control step may take from its scheduled start [s]; a later step is a deadline miss.
    "period" = the control period ``mpc.dt``."""
    lockstep_timeout: float
    """In lockstep, wait for the vehicle's next tick this long [s, wall] before declaring the link lost."""
    source_system: int
    """MAVLink system id of the bridge (a companion computer shares its vehicle's id)."""
    source_component: int
    """MAVLink component id of the bridge (MAV_COMP_ID_ONBOARD_COMPUTER = 191)."""
    allow_remote: bool
    """Allow listening sockets (``udpin:``, ``tcpin:``, the JSON deck stream) on non-loopback addresses.
    Off: anything on the network could otherwise inject a deck pose or a vehicle state."""
    offboard_retry_s: float
    """Window [s] from the first OFFBOARD request within which a TEMPORARILY_REJECTED answer (MAVLink's
    "try again") is retried, every ``command_timeout``; past it the flight aborts (``refused``)."""
    deck_max_tilt_deg: float
    """Deck pose sanity check: a deck normal more than this from vertical [deg] is implausible (a stream
    in the wrong frame or quaternion order) and aborts (``deck-implausible``)."""
    deck_height_range: tuple[float, float]
    """Deck pose sanity check: plausible heights of the deck centre [m], world z up (origin at the deck's
    mean position, as the geofence's)."""
    param_timeout: float
    """Wait this long [s, wall] for the PX4 parameters read before taking control (PARAM_VALUE)."""
    max_offboard_loss_t: float
    """Largest acceptable COM_OF_LOSS_T [s]: a vehicle reporting more is refused (PX4 flies the last
    setpoint that long when the bridge dies; the kill table of docs/flying.md)."""
    allow_unsafe_params: bool
    """Fly although a PX4 parameter is unsafe or unreadable (logged as a warning); also
    ``rvhmpc fly --allow-unsafe-params``."""
    setpoint: str
    """"rates": body rates + thrust; "attitude": the attitude the plan reaches + thrust
    (SET_ATTITUDE_TARGET with the body rates ignored), which a dead bridge freezes as an attitude."""
    signing_key: str | None = field(metadata={"none": "none"})
    """File holding the MAVLink 2 signing key (32 bytes raw, or 64 hex digits) of the vehicle link and a
    separate MAVLink deck link; "none": unsigned. With a key, unsigned or wrongly signed packets are
    dropped and counted. The key lives in a file (mode 600), never on the command line."""
    attitude_lead: tuple[float, float, float]
    """"attitude" setpoints: the attitude sent is the measured one rotated by the commanded body rates
    (roll, pitch, yaw) over this long [s], so that PX4's P attitude loop (gain K) turns the vehicle by
    the planned rotation within the control period dt: ``dt / (1 - exp(-K dt))``."""

    def __post_init__(self) -> None:
        _positive(
            self,
            "observe_time",
            "stream_lead_time",
            "heartbeat_timeout",
            "command_timeout",
            "abort_timeout",
            "lockstep_timeout",
            "offboard_retry_s",
            "param_timeout",
            "max_offboard_loss_t",
        )
        if not 0 < self.deck_max_tilt_deg < 90:
            raise ConfigError(f"deck_max_tilt_deg: must be in (0, 90) deg, got {self.deck_max_tilt_deg!r}")
        hr = self.deck_height_range
        if len(hr) != 2 or not all(math.isfinite(v) for v in hr) or not hr[0] < hr[1]:
            raise ConfigError(f"deck_height_range: need [low, high] in m with low < high, got {hr!r}")
        if self.setpoint not in SETPOINT_MODES:
            raise ConfigError(f"setpoint: must be one of {SETPOINT_MODES}, got {self.setpoint!r}")
        al = self.attitude_lead
        if len(al) != 3 or not all(math.isfinite(v) and 0 < v <= 2 for v in al):
            raise ConfigError(f"attitude_lead: need three times in (0, 2] s (roll, pitch, yaw), got {al!r}")
        if self.hover_thrust is not None and not (0.0 < self.hover_thrust < 1.0):
            raise ConfigError(f"hover_thrust: must be in (0, 1) or 'auto', got {self.hover_thrust!r}")
        if not (0 <= self.touchdown_idle_time <= 10):
            raise ConfigError(f"touchdown_idle_time: must be in [0, 10] s, got {self.touchdown_idle_time!r}")
        _integer(self, "command_retries", 0, 20)
        rl = self.rate_limits
        if rl is not None and (len(rl) != 3 or not all(math.isfinite(r) and r > 0 for r in rl)):
            raise ConfigError(f"rate_limits: need three positive finite rates [rad/s] or 'auto', got {rl!r}")
        if self.deadline is not None and not (math.isfinite(self.deadline) and self.deadline > 0):
            raise ConfigError(
                f"deadline: must be a positive number of seconds or 'period', got {self.deadline!r}"
            )
        _integer(self, "source_system", 1, 255, "a MAVLink id")
        _integer(self, "source_component", 1, 255, "a MAVLink id")


@dataclass(frozen=True)
class SupervisorConfig:
    """``[supervisor]``: the limits of the safety supervisor (:mod:`rvhmpc.bridge.supervisor`)."""

    state_max_age: float
    """Oldest acceptable vehicle state [s]."""
    deck_max_age: float
    """Oldest acceptable deck pose [s]; the EKF bridges short gaps, a longer one means its prediction is
    no longer fed."""
    camera_deck_max_age: float
    """Oldest acceptable deck pose of an onboard camera (``--deck camera:...``) [s], in place of
    ``deck_max_age``: the board leaves the image while the vehicle pitches towards the deck, and the EKF
    predicts through it (docs/camera.md)."""
    link_timeout: float
    """No HEARTBEAT from the vehicle for this long is a lost link [s]."""
    geofence_min: tuple[float, float, float]
    """Lower corner of the allowed box [m], world frame (ENU: x east, y north, z up), origin at the deck's
    mean position. Set it to your flight area."""
    geofence_max: tuple[float, float, float]
    """Upper corner of the allowed box [m]."""
    max_tilt_deg: float
    """Largest tilt of the thrust axis from vertical [deg]."""
    max_body_rate: float
    """Largest measured |p|, |q| or |r| [rad/s]."""
    max_infeasible_steps: int
    """M: more than M consecutive *landing* steps (the pilot committed) without a plan (no feasible
    horizon, an invalid input or a solver error) abort. Approach steps do not count: the approach is
    planned, not a failure. With M below ``mission.go_around_steps`` the supervisor aborts before the
    pilot would go around."""
    abort_mode: str
    """PX4 mode commanded on abort: "hold" (AUTO_LOITER: stays in the air for the operator) or "land"."""

    def __post_init__(self) -> None:
        _positive(
            self,
            "state_max_age",
            "deck_max_age",
            "camera_deck_max_age",
            "link_timeout",
            "max_tilt_deg",
            "max_body_rate",
        )
        if self.max_tilt_deg >= 90:
            raise ConfigError(f"max_tilt_deg: must be below 90 deg, got {self.max_tilt_deg!r}")
        lo, hi = self.geofence_min, self.geofence_max
        if len(lo) != 3 or len(hi) != 3 or not all(math.isfinite(v) for v in (*lo, *hi)):
            raise ConfigError("geofence_min/geofence_max: need three finite coordinates [m] each")
        if not all(a < b for a, b in zip(lo, hi)):
            raise ConfigError(
                f"geofence_max: every coordinate must exceed geofence_min {list(lo)}, got {list(hi)}"
            )
        _integer(self, "max_infeasible_steps", 0, 100)
        if self.abort_mode not in ABORT_MODES:
            raise ConfigError(f"abort_mode: must be one of {ABORT_MODES}, got {self.abort_mode!r}")


@dataclass(frozen=True)
class StandInConfig:
    """``[standin]``: the loopback PX4 stand-in (:mod:`rvhmpc.bridge.standin`). The vehicle is
    ``[vehicle]`` in ``[wind]``, the deck ``[deck]`` (measured with its noise), the start
    ``scenario.initial_offset``."""

    com_of_loss_t: float
    """PX4's COM_OF_LOSS_T [s]: OFFBOARD needs a setpoint this recent, and falls back to Hold when the
    stream is silent this long (PX4 with COM_OBL_RC_ACT = 5, Hold)."""
    land_speed: float
    """Descent speed of Land mode [m/s] (PX4's MPC_LAND_SPEED)."""
    auto_disarm_time: float
    """Disarm this long after touchdown [s] (PX4's COM_DISARM_LAND)."""
    state_rate: float
    """ODOMETRY rate in real time [Hz]."""
    deck_rate: float
    """Deck pose rate in real time [Hz]."""
    physics_dt: float
    """Physics and touchdown-check step [s] (RotorPy sub-steps within)."""
    start_armed: bool
    """Start armed in Hold at the start point (a pilot flew there) instead of disarmed and held there."""
    lockstep_timeout: float
    """In lockstep, wait for the bridge's reply this long [s, wall]; then run on without waiting."""
    connect_timeout: float
    """Wait this long for the first message of a bridge [s, wall]."""
    duration: float
    """Stop after this much simulated time [s]."""
    linger_after_disarm: float
    """Keep publishing this long after the post-touchdown disarm, then stop [s, simulated]."""
    deck_system: int
    """MAVLink system id of the simulated motion-capture system that publishes the deck pose."""
    deck_time_offset: float
    """Deck-motion time at the stand-in's time 0 [s]: shifts the deck's phase. In lockstep the bridge
    engages the landing bridge.observe_time + bridge.stream_lead_time + two ACK periods +
    mission.hover_time after the start (25.6 s by default): minus that puts the deck at the phase
    ``rvhmpc land`` engages at."""
    signing_key: str | None = field(metadata={"none": "none"})
    """MAVLink 2 signing key file of the stand-in's link (as ``bridge.signing_key``); "none": unsigned."""
    offboard_min_stream: float
    """OFFBOARD is TEMPORARILY_REJECTED until the setpoint stream has lasted this long [s] (PX4: the
    vehicle must already receive setpoints before the switch)."""
    offboard_rejects: int
    """Answer the first this many OFFBOARD requests TEMPORARILY_REJECTED (a busy commander), for tests."""
    odometry_velocity: str
    """ODOMETRY velocity frame: "ned" (LOCAL_NED, what PX4 >= 1.14 sends) or "body" (BODY_FRD, older)."""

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
        _non_negative(self, "auto_disarm_time", "linger_after_disarm")
        if not math.isfinite(self.deck_time_offset):
            raise ConfigError(
                f"deck_time_offset: must be a finite number of seconds, got {self.deck_time_offset!r}"
            )
        if self.physics_dt > 0.05:
            raise ConfigError(
                f"physics_dt: must be at most 0.05 s (one control period), got {self.physics_dt!r}"
            )
        _integer(self, "deck_system", 2, 255, "a MAVLink id (1 is the vehicle)")
        _non_negative(self, "offboard_min_stream")
        _integer(self, "offboard_rejects", 0, 1000)
        if self.odometry_velocity not in ODOMETRY_VELOCITIES:
            raise ConfigError(
                f"odometry_velocity: must be one of {ODOMETRY_VELOCITIES}, got {self.odometry_velocity!r}"
            )
