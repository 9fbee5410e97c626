"""What the loopback stand-in simulates besides the vehicle: the deck's timing, where its pose goes, faults,
and how it records a touchdown.

Faults (``rvhmpc vehicle --fault KIND@T[+D]``) start T seconds after the vehicle first entered OFFBOARD
(the one instant every bridge shares with the stand-in) and last D seconds (default: to the end;
``deck-nan``: one sample):

``state-stop``  no ODOMETRY;  ``deck-stop``  no deck pose;  ``deck-nan``  NaN deck pose;
``link-drop``   nothing in either direction (lockstep ticks excepted);
``state-jump``  the published position is off by ``STATE_JUMP`` (a glitch of the position estimate,
                e.g. a motion-capture swap): the pilot sees the vehicle where no landing is feasible.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.mission.touchdown import TouchdownReport
from rvhmpc.plants.wind import WindField
from rvhmpc.platform import make_deck
from rvhmpc.platform.sensing import DeckSensor
from rvhmpc.platform.state import DeckMotion
from rvhmpc.types import DeckState, VehicleState

__all__ = [
    "STATE_JUMP",
    "DeckOutput",
    "VehicleFault",
    "touchdown_dict",
    "FaultKind",
    "ShiftedDeck",
    "StandInWorld",
    "build_world",
    "parse_deck_output",
    "parse_fault",
]


class FaultKind(str, enum.Enum):
    STATE_STOP = "state-stop"
    DECK_STOP = "deck-stop"
    DECK_NAN = "deck-nan"
    LINK_DROP = "link-drop"
    STATE_JUMP = "state-jump"


#: Offset of the published position during a ``state-jump`` fault [m, world ENU]: 4 m up. Mid-descent the
#: vehicle then seems 5 m or more above the deck, beyond the 2.85 m from which a landing is feasible with
#: the default bounds (|v_z| <= 3 m/s, |a_z| <= 5 m/s^2 over N_max = 30 steps; default.toml), and no
#: horizon is.
STATE_JUMP = (0.0, 0.0, 4.0)


@dataclass(frozen=True)
class VehicleFault:
    """A simulated fault: ``kind`` from ``at`` seconds after the first OFFBOARD entry, for ``duration`` s
    (``inf``: to the end; 0: one sample)."""

    kind: FaultKind
    at: float
    duration: float = math.inf

    def active(self, t_rel: float | None, fired: bool = False) -> bool:
        if t_rel is None or t_rel < self.at:
            return False
        return (not fired) if self.duration == 0 else t_rel < self.at + self.duration


def parse_fault(spec: str) -> VehicleFault:
    """``KIND@T[+D]`` -> :class:`VehicleFault` (e.g. ``deck-nan@6.5``, ``link-drop@6+2``)."""
    kind, _, when = spec.partition("@")
    at, _, dur = when.partition("+")
    try:
        k = FaultKind(kind)
        t = float(at)
        d = float(dur) if dur else (0.0 if k is FaultKind.DECK_NAN else math.inf)
    except ValueError:
        kinds = ", ".join(f.value for f in FaultKind)
        raise ConfigError(
            f"--fault: {spec!r} is not KIND@T[+D] with KIND in {kinds} (e.g. link-drop@6+2)"
        ) from None
    if not (math.isfinite(t) and t >= 0 and d >= 0):
        raise ConfigError(f"--fault: {spec!r}: T and D must be >= 0 seconds")
    return VehicleFault(k, t, d)


@dataclass(frozen=True)
class DeckOutput:
    """Where the stand-in publishes the deck pose: "mocap", "landing-target" (MAVLink) or "udp-json"."""

    kind: str = "mocap"
    host: str | None = None
    port: int | None = None
    frame: str | None = None
    """udp-json: None (ENU, no ``"frame"`` key), "ENU" or "NED" (with the key), or "NED-unlabelled" (NED
    poses without the key: a sender in the wrong frame, for tests)."""


#: ``rvhmpc vehicle --deck`` prefixes of the udp-json outputs -> their :attr:`DeckOutput.frame`.
_JSON_OUTPUTS = {"udp-json:": None, "udp-json-ned:": "NED", "udp-json-ned-unlabelled:": "NED-unlabelled"}


def parse_deck_output(spec: str) -> DeckOutput:
    """``mocap``, ``landing-target``, ``udp-json:HOST:PORT`` (ENU), ``udp-json-ned:HOST:PORT`` (NED with
    ``"frame": "NED"``) or ``udp-json-ned-unlabelled:HOST:PORT`` (``rvhmpc vehicle --deck``)."""
    if spec in ("mocap", "landing-target"):
        return DeckOutput(spec)
    for prefix, frame in _JSON_OUTPUTS.items():
        if spec.startswith(prefix):
            host, _, port = spec[len(prefix) :].rpartition(":")
            if host and port.isdigit() and 0 < int(port) < 65536:
                return DeckOutput("udp-json", host, int(port), frame)
    raise ConfigError(
        f"--deck: {spec!r}; use mocap, landing-target, udp-json:HOST:PORT or udp-json-ned:HOST:PORT"
    )


@dataclass(frozen=True)
class ShiftedDeck:
    """A deck motion read ``offset`` seconds later than the simulation clock (states keep the clock's t)."""

    motion: DeckMotion
    offset: float

    def state(self, t: float) -> DeckState:
        s = self.motion.state(t + self.offset)
        return s if self.offset == 0.0 else dataclasses.replace(s, t=t)


@dataclass(frozen=True, eq=False)
class StandInWorld:
    """The simulated world of the stand-in, built as ``rvhmpc land`` builds a run's (same seeds).

    Attributes
    ----------
    deck : ShiftedDeck
        ``make_deck`` of ``[deck]``, read ``standin.deck_time_offset`` later.
    sensor : DeckSensor
        Its noisy pose (``deck.noise_position``, ``deck.noise_angle``).
    wind : WindField
        ``[wind]``; its gust, timed from the pilot's commit that the stand-in cannot see, never blows.
    start : VehicleState
        Hover at ``scenario.initial_offset`` from the deck centre at t = 0, with the deck's heading.
    plant : RotorPyPlant
        The X500 of ``[vehicle]`` in ``wind``, from ``start``.
    """

    deck: ShiftedDeck
    sensor: DeckSensor
    wind: WindField
    start: VehicleState
    plant: Any


def build_world(cfg: Config) -> StandInWorld:
    """The stand-in's deck, deck sensor, wind and vehicle (:class:`StandInWorld`)."""
    from rvhmpc.plants.rotorpy_plant import RotorPyPlant  # RotorPy only when a stand-in is built

    seed = cfg.scenario.seed
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]
    deck = ShiftedDeck(make_deck(cfg, streams[1]), cfg.standin.deck_time_offset)
    sensor = DeckSensor.from_config(cfg, deck, np.random.default_rng(seed))
    wind = WindField(cfg.wind, streams[2])
    d0 = deck.state(0.0)
    start = VehicleState.hover(
        np.asarray(d0.position) + np.asarray(cfg.scenario.initial_offset), yaw=float(d0.euler[2]), t=0.0
    )
    plant = RotorPyPlant.from_config(cfg, wind=None if wind.calm else wind, seed=seed, initial_state=start)
    return StandInWorld(deck, sensor, wind, start, plant)


def touchdown_dict(td: TouchdownReport | None) -> dict[str, Any] | None:
    """The stand-in's JSON record of a touchdown (SI units, the attitude error in degrees)."""
    if td is None:
        return None
    return {
        "time_s": td.time,
        "position_error_m": td.position_error,
        "normal_speed_mps": td.normal_speed,
        "tangential_speed_mps": td.tangential_speed,
        "attitude_error_deg": math.degrees(td.attitude_error),
        "clearance_m": td.clearance,
        "on_deck": td.on_deck,
    }
