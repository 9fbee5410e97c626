"""What the loopback stand-in simulates besides the vehicle: the deck, where its pose goes, and faults.

Faults (``rvhmpc vehicle --fault KIND@T[+D]``) start T seconds after the vehicle first entered OFFBOARD
(the one instant every bridge shares with the stand-in) and last D seconds (default: to the end;
``deck-nan``: one sample):

``state-stop``  no ODOMETRY;  ``deck-stop``  no deck pose;  ``deck-nan``  NaN deck pose;
``link-drop``   nothing in either direction (lockstep ticks excepted).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.platform.deck import sea_state_deck, static_deck, stewart_pitch_deck, table_iii_deck
from rvhmpc.platform.state import DeckMotion, DeckState

__all__ = [
    "DeckOutput",
    "Fault",
    "FaultKind",
    "ShiftedDeck",
    "deck_from_config",
    "parse_deck_output",
    "parse_fault",
]


class FaultKind(str, enum.Enum):
    STATE_STOP = "state-stop"
    DECK_STOP = "deck-stop"
    DECK_NAN = "deck-nan"
    LINK_DROP = "link-drop"


@dataclass(frozen=True)
class Fault:
    """A simulated fault: ``kind`` from ``at`` seconds after the first OFFBOARD entry, for ``duration`` s
    (``inf``: to the end; 0: one sample)."""

    kind: FaultKind
    at: float
    duration: float = math.inf

    def active(self, t_rel: float | None, fired: bool = False) -> bool:
        if t_rel is None or t_rel < self.at:
            return False
        return (not fired) if self.duration == 0 else t_rel < self.at + self.duration


def parse_fault(spec: str) -> Fault:
    """``KIND@T[+D]`` -> :class:`Fault` (e.g. ``deck-nan@6.5``, ``link-drop@6+2``)."""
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
    return Fault(k, t, d)


@dataclass(frozen=True)
class DeckOutput:
    """Where the stand-in publishes the deck pose: "mocap", "landing-target" (MAVLink) or "udp-json"."""

    kind: str = "mocap"
    host: str | None = None
    port: int | None = None


def parse_deck_output(spec: str) -> DeckOutput:
    """``mocap``, ``landing-target`` or ``udp-json:HOST:PORT`` (``rvhmpc vehicle --deck``)."""
    if spec in ("mocap", "landing-target"):
        return DeckOutput(spec)
    if spec.startswith("udp-json:"):
        host, _, port = spec[len("udp-json:") :].rpartition(":")
        if host and port.isdigit() and 0 < int(port) < 65536:
            return DeckOutput("udp-json", host, int(port))
    raise ConfigError(f"--deck: {spec!r}; use mocap, landing-target or udp-json:HOST:PORT")


def deck_from_config(cfg: Config) -> DeckMotion:
    """The true deck motion of ``cfg.deck`` (the same construction as ``rvhmpc land``'s)."""
    d = cfg.deck
    if d.kind == "table_iii":
        deck = table_iii_deck()
    elif d.kind == "stewart_pitch":
        deck = stewart_pitch_deck()
    elif d.kind == "sea_state":
        deck = sea_state_deck(d.significant_height, d.peak_period, seed=d.seed)
    else:
        deck = static_deck(np.radians([d.roll_deg, d.pitch_deg, 0.0]))
    return deck.scaled(d.amplitude_scale) if d.amplitude_scale != 1.0 else deck


@dataclass(frozen=True)
class ShiftedDeck:
    """A deck motion read ``offset`` seconds later than the simulation clock (states keep the clock's t)."""

    motion: DeckMotion
    offset: float

    def state(self, t: float) -> DeckState:
        s = self.motion.state(t + self.offset)
        return s if self.offset == 0.0 else dataclasses.replace(s, t=t)
