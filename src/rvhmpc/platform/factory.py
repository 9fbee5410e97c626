"""The true deck motion of a configuration (``[deck]``): one factory for simulations and the stand-in."""

from __future__ import annotations

import dataclasses

import numpy as np

from rvhmpc.config import Config
from rvhmpc.platform.deck import static_deck, stewart_pitch_deck, table_iii_deck
from rvhmpc.platform.sea_state import sea_state_deck
from rvhmpc.platform.state import DeckMotion

__all__ = ["make_deck"]


def make_deck(cfg: Config, rng: np.random.Generator | None = None) -> DeckMotion:
    """The true deck motion of ``cfg.deck`` (deck centre at the origin).

    ``deck.phase`` is added to every degree of freedom's sinusoid; "random" draws the six phases from
    ``rng`` (the run's seed; required then).
    """
    d = cfg.deck
    if d.phase is None:
        if rng is None:
            raise ValueError("rng: deck.phase = 'random' needs the run's generator")
        phase = rng.uniform(0.0, 2.0 * np.pi, 6)
    else:
        phase = np.full(6, d.phase)
    if d.kind == "table_iii":
        deck = table_iii_deck(phase=phase)
    elif d.kind == "stewart_pitch":
        deck = stewart_pitch_deck(d.stewart_pitch_deg, d.stewart_period, phase=float(phase[4]))
    elif d.kind == "sea_state":
        deck = sea_state_deck(d.significant_height, d.peak_period, seed=d.seed)
        deck = dataclasses.replace(deck, phase=deck.phase + phase[:, None])
    else:
        deck = static_deck(np.radians([d.roll_deg, d.pitch_deg, 0.0]))
    return deck.scaled(d.amplitude_scale) if d.amplitude_scale != 1.0 else deck
