"""The bridge's own touchdown estimate: the vehicle state against the pilot's deck estimate.

A flight has no true deck motion; the bridge judges the touchdown as ``rvhmpc land`` does, with
:class:`~rvhmpc.mission.touchdown.TouchdownDetector` of the config (the landing-gear feet of
``[vehicle]`` on the deck surface of ``deck.size``), against the deck EKF's estimate at the control
time. Contact is a foot on or below the estimated deck plane over the deck surface or its edge (or the
vehicle reporting ON_GROUND). The figures are those of the last control step *before* contact: after it
a real vehicle is stopped by the deck (and the stand-in attaches it), so the contact step's velocity is
not the touchdown velocity. Whether the contact was on the deck or on its edge (a miss) is the contact
step's; when only the vehicle's landed state tells (no foot reached the estimated plane), the touchdown
is on the deck if the centre of mass was over the deck surface.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rvhmpc.config import Config
from rvhmpc.mission.touchdown import TouchdownDetector, TouchdownReport
from rvhmpc.types import DeckState, VehicleState

__all__ = ["TouchdownWatch", "touchdown_from_dict", "touchdown_to_dict"]

#: A vehicle state this close to the control time is taken as at it [s].
SAME_TIME = 1e-6


class TouchdownWatch:
    """Watches the landing steps for the first contact (module docstring).

    Parameters
    ----------
    detector : TouchdownDetector
    deck_size : (2,) array_like  [m]
        Length and width of the deck surface.
    """

    def __init__(self, detector: TouchdownDetector, deck_size: tuple[float, float]) -> None:
        self.detector = detector
        self._half = 0.5 * np.asarray(deck_size, dtype=float)
        self._last: tuple[VehicleState, DeckState] | None = None

    @classmethod
    def from_config(cls, cfg: Config) -> TouchdownWatch:
        """The watch of ``cfg``'s landing gear (``[vehicle]``) and deck surface (``deck.size``)."""
        return cls(TouchdownDetector.from_config(cfg), cfg.deck.size)

    def update(self, state: VehicleState, deck: DeckState, landed: bool = False) -> TouchdownReport | None:
        """One landing step: the touchdown report at the first contact, else None.

        Parameters
        ----------
        state : VehicleState
            The latest vehicle state (re-stamped to ``deck.t`` when older: at most a state period).
        deck : DeckState
            The deck estimate at the control time.
        landed : bool
            The vehicle reports it is on the ground (PX4's landed state).
        """
        if abs(state.t - deck.t) > SAME_TIME:
            state = dataclasses.replace(state, t=deck.t)
        contact = self.detector.check(state, deck)
        if (contact is None and not landed) or self._last is None:
            self._last = (state, deck)
            return None
        report = self.detector.report(*self._last)
        on_deck = (
            bool(np.all(np.abs(report.position_offset_deck) <= self._half))
            if contact is None
            else contact.on_deck
        )
        return dataclasses.replace(report, on_deck=on_deck)


def touchdown_to_dict(td: TouchdownReport) -> dict:
    """Every field of a :class:`TouchdownReport` (SI units, rad), JSON-ready."""
    out = {}
    for f in dataclasses.fields(td):
        v = getattr(td, f.name)
        out[f.name] = v.tolist() if hasattr(v, "tolist") else v
    return out


def touchdown_from_dict(d: dict) -> TouchdownReport:
    """Inverse of :func:`touchdown_to_dict`."""
    names = {f.name for f in dataclasses.fields(TouchdownReport)}
    kw = {k: (np.asarray(v, dtype=float) if isinstance(v, list) else v) for k, v in d.items() if k in names}
    return TouchdownReport(**kw)
