"""Reusing one landing pilot across the runs of a campaign, and memoised deck states.

A :class:`~rvhmpc.mission.LandingPilot` costs a controller build (the fast solver's offline data of every
horizon) and is exact to reset (:meth:`LandingPilot.reset`: a reset pilot gives the same landing as a
new one). A campaign's runs differ in what only the plant, the deck motion and the sensors read (the
seed, the start, the deck's phase, the wind, the computation delay), so one pilot serves every run whose
configuration agrees on the rest: :func:`pilot_key` drops the fields that only the plant side reads, and
:class:`PilotPool` keeps one pilot per key in each worker. The pilot's reset clears the horizon solvers'
warm starts too (they change the last bits of a result, so a run would otherwise depend on the runs its
worker did before it).

The pilot keeps the configuration it was built from, and a :class:`~rvhmpc.mission.LandingResult` carries
the pilot's configuration; :meth:`PilotPool.result_for` puts the run's own configuration back.

:class:`MemoDeck` caches the states of a deck by time, for a deck that every run of a campaign shares (the
static deck of Table II): the runs step on the same time grid, so after the first run every state is a
look-up.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Hashable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.experiments.landing import run_landing
from rvhmpc.mission import LandingPilot, LandingResult
from rvhmpc.platform import make_deck
from rvhmpc.platform.state import DeckMotion
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import DeckState

__all__ = ["PLANT_SIDE_FIELDS", "MemoDeck", "PilotPool", "pilot_key"]

#: Config fields that only the plant side reads (the plant, the true deck motion, the sensor noise
#: generator, the delay model of the simulation), never the pilot; "*" is a whole section. A field not
#: listed here is part of the pilot's key, so a field added later errs on the safe side.
PLANT_SIDE_FIELDS: dict[str, tuple[str, ...] | str] = {
    "scenario": ("seed", "initial_offset", "plant", "delay"),
    "deck": (
        "kind",
        "amplitude_scale",
        "phase",
        "stewart_pitch_deg",
        "stewart_period",
        "significant_height",
        "peak_period",
        "roll_deg",
        "pitch_deg",
        "seed",
    ),
    "wind": "*",
}
#: Pilots kept per worker (each holds a controller of a few MB).
MAX_PILOTS = 16
#: Deck states kept by a :class:`MemoDeck`.
MAX_DECK_STATES = 200_000


def pilot_key(cfg: Config) -> Hashable:
    """What a pilot built from ``cfg`` depends on: ``cfg`` without :data:`PLANT_SIDE_FIELDS`."""
    out: list[Hashable] = []
    for f in dataclasses.fields(cfg):
        section = getattr(cfg, f.name)
        if f.name == "axes":
            out.append(("axes", tuple(sorted(section.items()))))
            continue
        skip = PLANT_SIDE_FIELDS.get(f.name, ())
        if skip == "*":
            continue
        out.append(
            (
                f.name,
                tuple(
                    (g.name, getattr(section, g.name))
                    for g in dataclasses.fields(section)
                    if g.name not in skip
                ),
            )
        )
    return tuple(out)


class PilotPool:
    """One :class:`LandingPilot` per :func:`pilot_key`, built on first use and reset before every run.

    Parameters
    ----------
    tubes : mapping of str -> AxisTube
        The tubes every pilot of the pool uses.
    max_pilots : int
        Least recently used pilots beyond this many are dropped.
    """

    def __init__(self, tubes: Mapping[str, AxisTube], max_pilots: int = MAX_PILOTS) -> None:
        self.tubes = dict(tubes)
        self.max_pilots = int(max_pilots)
        self._pilots: OrderedDict[Hashable, LandingPilot] = OrderedDict()
        self.built = 0
        """Pilots built so far (a test counts reuses with it)."""

    def __len__(self) -> int:
        return len(self._pilots)

    def get(self, cfg: Config, deck: DeckMotion | None = None) -> LandingPilot:
        """The pilot for ``cfg``, reset (``deck``: the true motion of an ideal predictor)."""
        key = pilot_key(cfg)
        pilot = self._pilots.get(key)
        if pilot is None:
            pilot = LandingPilot.from_config(cfg, self.tubes, deck)
            _warm_up(pilot)
            self.built += 1
            self._pilots[key] = pilot
            while len(self._pilots) > self.max_pilots:
                self._pilots.popitem(last=False)
        else:
            self._pilots.move_to_end(key)
            pilot.reset(deck)  # its controller's warm starts cleared too (RobustVHMPC.reset)
        return pilot

    def land(self, cfg: Config, initial_offset: NDArray[np.float64] | None = None) -> LandingResult:
        """:func:`~rvhmpc.experiments.landing.run_landing` of ``cfg`` with the pool's pilot and tubes.

        Parameters
        ----------
        cfg : Config
            The run's configuration (seed, deck phase, wind, delay: everything).
        initial_offset : (3,) ndarray, optional
            The start [m] from the deck centre (default ``scenario.initial_offset``).
        """
        # An ideal predictor needs a deck to be built with; run_landing resets it to the run's own deck.
        placeholder = None if cfg.deck.use_ekf else make_deck(cfg, np.random.default_rng(0))
        pilot = self.get(cfg, placeholder)
        return self.result_for(cfg, run_landing(cfg, self.tubes, initial_offset=initial_offset, pilot=pilot))

    @staticmethod
    def result_for(cfg: Config, result: LandingResult) -> LandingResult:
        """``result`` with the run's configuration (a reused pilot reports the one it was built from)."""
        return result if result.config is cfg else dataclasses.replace(result, config=cfg)


def _warm_up(pilot: LandingPilot) -> None:
    """One horizon search over every horizon before the first run, so that no run's solve time includes
    loading the compiled kernels (~0.3 s in a fresh process); the pilot is reset after it."""
    mpc = pilot.controller.mpc
    x = {a: np.zeros(qp.n) for a, qp in mpc.qps.items()}
    r = {a: np.zeros((mpc.N_max + 1, qp.n)) for a, qp in mpc.qps.items()}
    mpc.reset()
    mpc.step(x, r)
    mpc.reset()  # the warm starts too: a run's numbers do not depend on the runs its worker did before


class MemoDeck:
    """A deck whose states are computed once per time (the same object for the same ``t``).

    Parameters
    ----------
    deck : DeckMotion
    """

    def __init__(self, deck: DeckMotion) -> None:
        self.deck = deck
        self._states: dict[float, DeckState] = {}

    def state(self, t: float) -> DeckState:
        """The deck state at ``t`` [s] (:meth:`DeckMotion.state`)."""
        s = self._states.get(t)
        if s is None:
            if len(self._states) >= MAX_DECK_STATES:
                self._states.clear()
            s = self._states[t] = self.deck.state(t)
        return s
